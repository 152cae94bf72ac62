"""The conformance library itself (fvm.material.conformance): every check fails on a LinearElastic
broken in exactly the rule it checks, and passes on it otherwise; an engine registered by entry
point runs the same checks."""
import subprocess
import sys

import numpy as np
import pytest

from fvm.material import LinearElastic, MaterialLost, check_dt, check_spin, check_strain_rate, conformance
from fvm.material.conformance import CHECKS, Case, ConformanceError, check_case
from fvm.material.measures import isotropic




class Scaled(LinearElastic):
    """Needs the zone-data key ``stiffness`` (> 0, [nz]): K and G times it."""

    def initialize(self, stress, stiffness=None, **zone_data):
        if stiffness is None or not np.all(np.asarray(stiffness, float) > 0):
            raise ValueError(f"stiffness: must be > 0 per zone, got {stiffness}")
        super().initialize(stress, **zone_data)
        self._K, self._G = self._K * stiffness, self._G * stiffness


class Failing(LinearElastic):
    """``fail()`` stands for a dead worker: steps raise ``error`` naming the zones until restore."""
    error = MaterialLost

    def initialize(self, stress, **zone_data):
        super().initialize(stress, **zone_data)
        self.failed = False

    def fail(self):
        self.failed = True
        return range(self.nz)

    def _step(self, strain_rate, dt, spin):
        if self.failed:
            raise self.error(f"zones {list(range(self.nz))}: the worker died")
        return super()._step(strain_rate, dt, spin)

    def restore(self, state):
        super().restore(state)
        self.failed = False


def case(cls=LinearElastic, **kw):
    """A case of two zones at 100 kPa of ``cls`` (a LinearElastic: E = 50 MPa, nu = 0.3)."""
    return Case(kw.pop("name", cls.__name__), lambda: cls.from_young(50e6, 0.3), isotropic(100e3, 2), **kw)


STIFFNESS = {"stiffness": np.array([1.0, 2.0])}
GOOD = [case(), case(Scaled, zone_data=STIFFNESS), case(Failing, fail=Failing.fail, lost=True),
        case(type("FailingForGood", (Failing,), {"error": RuntimeError}), fail=Failing.fail)]


# ---- one LinearElastic broken in each rule -------------------------------------------------------
class AnyStress(LinearElastic):
    """Rule 1: takes a stress of any shape."""

    def initialize(self, stress, **zone_data):
        self.stress = np.array(stress, float)
        self._K = self._G = np.full(len(self.stress), 1e7)


class RefusesUnknownKeys(LinearElastic):
    """Rule 1: refuses zone data it does not use."""

    def initialize(self, stress, depth=None, elevation=None, **zone_data):
        if zone_data:
            raise ValueError(f"unknown zone data {sorted(zone_data)}")
        super().initialize(stress)


class DefaultsAMissingKey(Scaled):
    """Rule 1: a needed key missing (or NaN) is taken as 1."""

    def initialize(self, stress, stiffness=None, **zone_data):
        s = np.nan_to_num(np.asarray(1.0 if stiffness is None else stiffness, float), nan=1.0)
        super().initialize(stress, stiffness=s, **zone_data)


class NoCommit(LinearElastic):
    """Rule 2: every step from the initial stress."""

    def _step(self, strain_rate, dt, spin):
        keep = self.stress.copy()
        out = super()._step(strain_rate, dt, spin)
        self.stress = keep
        return out


class HiddenStartUp(LinearElastic):
    """Rule 2: a material's first step is a half step, counted outside state()."""

    def initialize(self, stress, **zone_data):
        super().initialize(stress, **zone_data)
        self.steps = 0

    def _step(self, strain_rate, dt, spin):
        self.steps += 1
        return super()._step(strain_rate, dt * (0.5 if self.steps == 1 else 1.0), spin)


class AcceptsZeroDt(LinearElastic):
    """Rule 3: dt = 0 taken as a step."""

    def step(self, strain_rate, dt, spin=None):
        check_strain_rate(strain_rate, self.nz)
        check_spin(spin, self.nz)
        if not (dt >= 0 and np.isfinite(dt)):
            raise ValueError(f"dt: must be finite and >= 0 s, got {dt}")
        return self._step(np.asarray(strain_rate, float), float(dt), spin)


class UncheckedShapes(LinearElastic):
    """Rule 4: strain_rate and spin not checked."""

    def step(self, strain_rate, dt, spin=None):
        return self._step(np.asarray(strain_rate, float), check_dt(dt), spin)


class KeepsItsResult(LinearElastic):
    """Rule 5: the returned array is the material's own stress."""

    def _step(self, strain_rate, dt, spin):
        self.stress = self.stress.copy()
        super()._step(strain_rate, dt, spin)
        return self.stress


class SharedModuli(LinearElastic):
    """Rule 6: moduli() returns the material's own arrays."""

    def moduli(self):
        return self._K, self._G


class StateByReference(LinearElastic):
    """Rule 7: state() returns the material's own stress."""

    def state(self):
        return {"stress": self.stress}


class AnyZoneCount(LinearElastic):
    """Rule 7: restore takes a state of another zone count."""

    def restore(self, state):
        self.stress = np.array(state["stress"], float)


class ClosesOnce(LinearElastic):
    """Rule 8: a second close() raises."""

    def initialize(self, stress, **zone_data):
        super().initialize(stress, **zone_data)
        self.closed = False

    def close(self):
        if getattr(self, "closed", False):
            raise RuntimeError("already closed")
        self.closed = True


class LeavesAChild(LinearElastic):
    """Rule 8: a child process close() does not end."""
    started = []

    def initialize(self, stress, **zone_data):
        super().initialize(stress, **zone_data)
        self.started.append(subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"]))


class DtWithoutValue(LinearElastic):
    """Rule 9: a bad dt named without its value."""

    def step(self, strain_rate, dt, spin=None):
        if not (dt > 0 and np.isfinite(dt)):
            raise ValueError("dt: must be finite and > 0 s")
        return super().step(strain_rate, dt, spin)


class FailsAnonymously(Failing):
    """Rule 9: a failure of the engine that names no zone."""
    error = RuntimeError

    def _step(self, strain_rate, dt, spin):
        if self.failed:
            raise RuntimeError("the worker died")
        return super()._step(strain_rate, dt, spin)


class ForgetsAfterALoss(Failing):
    """Rule 10: restore after a loss keeps the current stress instead of the state's."""

    def restore(self, state):
        if not self.failed:
            super().restore(state)
        self.failed = False


class LostAsPlainError(Failing):
    """Rule 10: a loss raised as a plain RuntimeError (naming the zones), not MaterialLost."""
    error = RuntimeError


BROKEN = {
    "rule1": [case(AnyStress), case(RefusesUnknownKeys), case(DefaultsAMissingKey, zone_data=STIFFNESS)],
    "rule2": [case(NoCommit), case(HiddenStartUp)],
    "rule3": [case(AcceptsZeroDt)],
    "rule4": [case(UncheckedShapes)],
    "rule5": [case(KeepsItsResult)],
    "rule6": [case(SharedModuli)],
    "rule7": [case(StateByReference), case(AnyZoneCount)],
    "rule8": [case(ClosesOnce), case(LeavesAChild)],
    "rule9": [case(DtWithoutValue), case(FailsAnonymously, fail=Failing.fail)],
    "rule10": [case(ForgetsAfterALoss, fail=Failing.fail, lost=True), case(LostAsPlainError, fail=Failing.fail,
                                                                            lost=True)],
}
BROKEN_PARAMS = [pytest.param(rule, c, id=f"{rule}-{c.name}") for rule, cs in BROKEN.items() for c in cs]


@pytest.fixture(autouse=True)
def no_child_left():
    yield
    for p in LeavesAChild.started:
        p.kill()
        p.wait()
    LeavesAChild.started.clear()


def test_every_numbered_rule_has_a_check_and_a_broken_engine():
    assert [f"rule{i}" for i in range(1, 11)] == [n for n in CHECKS if n.startswith("rule")] == list(BROKEN)


@pytest.mark.parametrize("good", GOOD, ids=lambda c: c.name)
def test_every_check_passes_on_a_conforming_engine(good):
    applies = {"rule9": good.fail is not None, "rule10": good.lost}   # all of the rule (else a part or none)
    assert conformance.check_case(good) == {n: applies.get(n, True) for n in CHECKS}


@pytest.mark.parametrize("rule, broken", BROKEN_PARAMS)
def test_a_broken_engine_fails_the_check_of_its_rule(rule, broken):
    with pytest.raises(ConformanceError, match=rf"^{broken.name} {rule}: "):
        check_case(broken, [rule])


@pytest.mark.parametrize("rule, broken", BROKEN_PARAMS)
def test_a_broken_engine_passes_every_other_check(rule, broken):
    others = [n for n in CHECKS if n != rule]
    assert set(check_case(broken, others)) == set(others)   # check_case raises on the first failing check


def test_an_engine_registered_by_entry_point_runs_the_same_checks(monkeypatch):
    from fvm.material import registry

    class ThirdParty:
        def conformance_cases(self):
            return [case(name="third-party"), case(NoCommit)]

    class EntryPoint:
        name = "third_party"

        def load(self):
            return ThirdParty

    monkeypatch.setattr(registry, "entry_points", lambda group: [EntryPoint()] if group == registry.GROUP else [])
    engine = registry.available_engines()["third_party"]
    assert [c.name for c in registry.conformance_cases_of(engine)] == ["third-party", "NoCommit"]
    with pytest.raises(ConformanceError, match="NoCommit rule2: a second step gave the first's stress"):
        conformance.check_engine(engine)
    good = type("Good", (), {"conformance_cases": lambda self: [case()]})()
    assert conformance.check_engine(good)["LinearElastic"]["rule7"]
