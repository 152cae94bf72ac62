"""The host's plug points (fvm/core/protocol.py): each plug-in meets its contract, the host uses a
pore-pressure model, a damping and a condition through the contract only, a step is its stages,
and the one run loop stops on its stop callback."""
import numpy as np
import pytest

from fvm.core import protocol
from fvm.core.boundary import (CompliantBase, Fixed, PrescribedAcceleration, PrescribedVelocity, Pressure, Reactions,
                               Tied, column_levels)
from fvm.core.damping import LocalDamping, RayleighDamping
from fvm.core.flow import Drained, Flow, Inflow
from fvm.core.hydro import Undrained
from fvm.core.model import Model
from fvm_helpers import elastic_column, gaussian_pulse, shake_base

PULSE = gaussian_pulse(0.05, 20.0, 0.05)


def shaken(hydro=None, damping=None, steps=300):
    model, _, _ = elastic_column(20, 10.0, hydro=hydro, gravity=(0.0, 0.0, -9.81))
    model.damping = damping
    shake_base(model, "z", PULSE)
    model.initialize(np.zeros((20, 3, 3)), np.zeros(20))
    model.run(np.inf, steps=steps)
    return model


def test_the_core_plug_ins_meet_their_contracts():
    model, _, _ = elastic_column(4, 4.0)
    mesh = model.mesh
    assert isinstance(Undrained(2e9), protocol.PorePressure)
    assert isinstance(Flow(mesh, 2e9, 1.0, 1e-4), protocol.PorePressure)
    assert all(isinstance(d, protocol.Damping) for d in (LocalDamping(), RayleighDamping(0.02, 5.0)))
    faces, nodes = mesh.face_sets["zmin"], mesh.node_sets["zmin"]
    conditions = [Fixed(nodes), Tied(column_levels(mesh)), Pressure(faces, 1e3), Reactions(nodes),
                  PrescribedVelocity(nodes, "x", PULSE), PrescribedAcceleration(nodes, "x", PULSE),
                  CompliantBase(faces, 2200.0, 1600.0, 800.0, "x", PULSE), Drained(faces), Inflow(faces, 1e-5)]
    assert all(isinstance(c, protocol.Condition) for c in conditions)
    velocity = [c for c in conditions if isinstance(c, protocol.VelocityHistory)]
    force = [c for c in conditions if isinstance(c, protocol.ForceHistory)]
    assert [type(c) for c in velocity] == [PrescribedVelocity, PrescribedAcceleration]
    assert [type(c) for c in force] == [CompliantBase]


class Coefficients:
    """A damping known by its coefficients only (not a class of fvm.core.damping)."""

    def __init__(self, of):
        self.of = of

    def coefficients(self):
        return self.of.coefficients()


@pytest.mark.parametrize("damping", [RayleighDamping(0.05, 5.0), LocalDamping(0.3)], ids=["rayleigh", "local"])
def test_a_damping_is_used_through_its_coefficients(damping):
    a, b = shaken(damping=damping), shaken(damping=Coefficients(damping))
    assert a.dt == b.dt and np.array_equal(a.v, b.v) and np.array_equal(a.effective_stress, b.effective_stress)


class Held(Undrained):
    """A pore-pressure model that did the undrained increment itself, and changed nothing."""

    def update(self, dt, gravity, strain_rate):
        return True


def test_a_pore_pressure_model_plugs_in_through_update():
    moved, held = shaken(hydro=Undrained(2e9)), shaken(hydro=Held(2e9))
    assert np.ptp(moved.pore_pressure()) > 0
    assert np.array_equal(held.pore_pressure(), np.zeros(20))


BOUNDARY_METHODS = ("fix", "release", "tie_nodes", "add_dashpot", "add_load", "add_history")
READ = ("x", "mass", "gravity", "internal_force", "external_force", "fixed", "tie", "dashpot")


class BoundaryOnly:
    """A model whose arrays a condition may read and not write; its boundary methods record their calls."""

    def __init__(self, model):
        object.__setattr__(self, "calls", [])
        for name in READ:
            array = np.array(getattr(model, name))
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    def __setattr__(self, name, value):
        raise AttributeError(f"a condition set model.{name}")

    def __getattr__(self, name):
        if name not in BOUNDARY_METHODS:
            raise AttributeError(f"a condition used model.{name}, not a boundary method")
        return lambda *args: self.calls.append(name)


def test_conditions_write_through_the_boundary_methods_only():
    model, _, _ = elastic_column(4, 4.0)
    mesh = model.mesh
    faces, nodes = mesh.face_sets["zmin"], mesh.node_sets["zmin"]
    expected = [(Fixed(nodes), ["fix"]), (Tied(column_levels(mesh)), ["tie_nodes"] * 5),
                (Pressure(faces, 1e3), ["add_load"]), (Reactions(nodes), ["add_load", "release"]),
                (PrescribedVelocity(nodes, "x", PULSE), ["add_history"]),
                (CompliantBase(faces, 2200.0, 1600.0, 800.0, "x", PULSE), ["add_dashpot"] * 3 + ["add_history"])]
    for condition, calls in expected:
        stub = BoundaryOnly(model)
        condition.apply(stub)
        assert stub.calls == calls, type(condition).__name__


def test_a_step_is_its_stages_in_order():
    assert Model.STAGES == ("kinematics", "material", "pore_pressure", "forces", "integrate", "conditions",
                            "positions")
    a, b = shaken(hydro=Undrained(2e9), steps=50), shaken(hydro=Undrained(2e9), steps=50)
    a.step()
    for name in Model.STAGES:
        getattr(b, f"_stage_{name}")()
    for key in ("v", "u", "effective_stress", "internal_force", "acceleration"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    assert a.time == b.time and a.n_steps == b.n_steps and np.array_equal(a.pore_pressure(), b.pore_pressure())


def test_the_run_loop_stops_on_its_stop_callback_after_the_callbacks():
    model = shaken(steps=0)
    seen = []
    model.run(np.inf, lambda m: seen.append(m.n_steps), steps=100, stop=lambda m: m.n_steps == 7)
    assert model.n_steps == 7 and seen == list(range(1, 8))


def test_the_equilibrium_is_the_run_loop_with_a_stop_callback():
    model, _, _ = elastic_column(10, 10.0, gravity=(0.0, 0.0, -9.81))
    model.add(Tied(column_levels(model.mesh)), Fixed(model.mesh.node_sets["zmin"]))
    model.initialize(np.zeros((10, 3, 3)))
    checks = []
    steps = model.solve_equilibrium(1e-4, progress=lambda k, r: checks.append((k, r)))
    assert steps == checks[-1][0] and [k for k, _ in checks] == list(range(10, steps + 1, 10))
    assert checks[-1][1] < 1e-4 <= checks[-2][1] and model.n_steps == 0 and model.time == 0.0
    with pytest.raises(RuntimeError, match="still above"):
        elastic = elastic_column(10, 10.0, gravity=(0.0, 0.0, -9.81))[0]
        elastic.add(Fixed(elastic.mesh.node_sets["zmin"]))
        elastic.initialize(np.zeros((10, 3, 3)))
        elastic.solve_equilibrium(1e-4, max_steps=25)
