"""Mandel's problem (issue 17's 2-D drained-to-undrained check): the host's flow coupling against
the analytic solution, including the Mandel-Cryer rise of the core's pore pressure."""
import numpy as np
import pytest

from fvm.core.flow import Flow
from fvm.lab.mandel import MandelSolution, mandel

E, NU, M, K, LOAD = 50e6, 0.2, 4e8, 1e-4, 100e3       # Pa, -, Pa, m/s, Pa (compression)
BULK, SHEAR = E / (3 * (1 - 2 * NU)), E / (2 * (1 + NU))


def test_the_analytic_solution_meets_its_own_limits():
    """Independent identities of the series: the undrained start (uniform p0 = load B (1 + nu_u) / 3,
    platen strain load (1 - nu_u) / 2G), the drained end (load (1 - nu) / 2G, no pressure), and
    the consolidation coefficient in Cheng & Detournay's form."""
    s = MandelSolution(BULK, SHEAR, 1.0, M, K, 1.0, LOAD, terms=2000)
    assert s.p0 == pytest.approx(LOAD * s.skempton * (1 + s.nu_u) / 3)
    early = s.pore_pressure([0.0, 0.3, 0.6], [1e-7 / s.time_factor(1.0)])
    assert early / s.p0 == pytest.approx(np.ones((1, 3)), abs=2e-3)
    assert s.platen_strain([0.0])[0] == pytest.approx(LOAD * (1 - s.nu_u) / (2 * SHEAR), rel=1e-3)
    assert s.platen_strain([1e3])[0] == pytest.approx(LOAD * (1 - s.nu) / (2 * SHEAR), rel=1e-12)
    assert np.abs(s.pore_pressure([0.0, 0.5], [1e3])).max() < 1e-12 * s.p0
    mobility = K / (1000 * 9.81)
    cheng = (2 * mobility * s.skempton ** 2 * SHEAR * (1 - s.nu) * (1 + s.nu_u) ** 2
             / (9 * (1 - s.nu_u) * (s.nu_u - s.nu)))
    assert s.c == pytest.approx(cheng, rel=1e-12)


def _errors(run):
    return np.abs(run["pore_pressure"] - run["exact_pore_pressure"]).max(axis=1) / run["solution"].p0


def test_mandel_problem():
    """Quarter strip, 20 x 5 zones: the undrained state, then p(x) within 1 % of p0 at T = 0.05-1
    (3 % at T = 0.01, where the platen's own settling lags), the core's pore pressure rising above
    p0 (analytic 1.09 p0 at T = 0.05), and the platen's strain within 1 %."""
    run = mandel(young=E, poisson=NU, biot_modulus=M, permeability=K, load=LOAD)
    s = run["solution"]
    assert run["p_undrained"] == pytest.approx(np.full_like(run["p_undrained"], s.p0), rel=1e-4)
    assert run["strain_undrained"] == pytest.approx(s.platen_strain([0.0])[0], rel=1e-3)
    err = _errors(run)
    assert err[0] < 0.03 and err[1:].max() < 0.01, err
    core = run["pore_pressure"][1, np.argmin(run["x"])] / s.p0
    assert core > 1.05, core        # the Mandel-Cryer effect
    assert run["platen_strain"] == pytest.approx(run["exact_platen_strain"], rel=0.01)


def test_mandel_sees_the_lateral_strain_in_the_coupling(monkeypatch):
    """A flow whose undrained term keeps the vertical strain rate only (tr D -> D_zz) passes
    Terzaghi's 1-D test unchanged, and fails Mandel's by far."""
    step = Flow.update

    def vertical_only(self, dt, gravity, strain_rate=None):
        if strain_rate is not None:
            vertical = np.zeros_like(strain_rate)
            vertical[:, 2, 2] = strain_rate[:, 2, 2]
            strain_rate = vertical
        return step(self, dt, gravity, strain_rate)

    monkeypatch.setattr(Flow, "update", vertical_only)
    err = _errors(mandel(young=E, poisson=NU, biot_modulus=M, permeability=K, load=LOAD))
    assert err[1:].max() > 0.1, err
