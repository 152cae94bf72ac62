"""YADE's Cundall damping in a periodic REV acts on each sphere's velocity fluctuation about the
cell's homogeneous flow, not on its absolute velocity: the macro-scale motion the host imposes is
not damped (issue 14, item 4). Checked on the installed YADE, because the REV's dynamics rest on it."""
import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.yade

PROBE = r"""
import json
from rev_yade.dem import yadeenv
y = yadeenv.load()
O, utils, w = y.O, y.utils, y.w
out = {}
for rate in (0.0, 5.0):
    O.reset(); O.periodic = True; O.cell.setBox(1, 1, 1)
    b = O.bodies[O.bodies.append(utils.sphere((0.9, 0.5, 0.5), 0.01))]
    O.engines = [w.ForceResetter(), w.NewtonIntegrator(damping=DAMPING, gravity=(-10, 0, 0))]
    O.dt = 1e-5
    O.cell.velGrad = y.Matrix3(rate, 0, 0, 0, 0, 0, 0, 0, 0)
    b.state.vel = O.cell.velGrad * b.state.pos
    O.run(STEPS, True)
    out[rate] = float((b.state.vel - O.cell.velGrad * b.state.pos)[0])
print("RESULT", json.dumps(out))
"""


@pytest.mark.parametrize("damping", [0.6, 0.2])
def test_damping_acts_on_the_fluctuation_not_on_the_cells_flow(damping):
    """A free sphere under a body force g = -10 m/s2 along x, at x = 0.9 m in a cell stretching at
    5 /s (mean-flow velocity +4.5 m/s there, against g): its fluctuation velocity after n steps is
    (1 - d) g n dt, as in a still cell. Damping the absolute velocity would give (1 + d) g n dt."""
    steps, dt, g = 200, 1e-5, -10.0
    code = PROBE.replace("DAMPING", repr(damping)).replace("STEPS", str(steps))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    fluct = json.loads(out.split("RESULT", 1)[1])
    damped = (1 - damping) * g * steps * dt
    assert fluct["0.0"] == pytest.approx(damped, rel=1e-9)
    # the stretching cell's homothetic update changes the fluctuation by about 3 % over these steps
    assert fluct["5.0"] == pytest.approx(damped, rel=0.05)
    assert abs(fluct["5.0"] - damped) < 0.1 * abs(fluct["5.0"] - (1 + damping) * g * steps * dt)
