"""The Material contract run as checks: one per numbered rule of ``fvm.material.protocol``, on an
engine's own small cases, and :class:`MaterialBase`, whose ``step`` validates (rules 3, 4) for
every engine that derives from it.

An engine of the registry (``fvm.material.registry``) supplies ``conformance_cases() ->
list[Case]``; a plug-in's tests run the same checks as ours, at once::

    from fvm.material.conformance import check_engine
    check_engine(MyEngine())     # ConformanceError naming the case and the rule

or one test per case and check (``CHECKS``: name -> check)::

    @pytest.mark.parametrize("case, check", conformance.pairs(MyEngine().conformance_cases()))
    def test_contract(case, check):
        conformance.check_case(case, [check])

A check returns True where it checked, False where the rule does not apply to the case (rules 9
and 10 without a failure to provoke); :func:`check_case` turns any error into ConformanceError.
"""
from __future__ import annotations

import glob
import os
import re
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .protocol import (Diagnostics, Material, MaterialLost, NominalCost, Probe, Provenance, Timing, check_step)


class MaterialBase:
    """Base of an engine: ``step`` checks its arguments (rules 3, 4) and calls ``_step(strain_rate,
    dt, spin)`` with a float ``[nz, 3, 3]`` strain rate (1/s), a float dt > 0 (s) and spin None or
    float ``[nz, 3, 3]`` (1/s). A subclass sets ``nz``, the zones ``initialize`` fixed (0 before)."""

    nz: int = 0

    def step(self, strain_rate, dt, spin=None) -> np.ndarray:
        return self._step(*check_step(strain_rate, dt, spin, self.nz))

    def _step(self, strain_rate: np.ndarray, dt: float, spin: np.ndarray | None) -> np.ndarray:
        raise NotImplementedError(f"{type(self).__name__}._step")


class ConformanceError(AssertionError):
    """A case broke a rule; the message names the case, the check and what it saw."""


@dataclass
class Case:
    """A small conformance case of one engine (a few zones, a few steps).

    ``make()`` gives a material not yet initialized; ``stress`` ``[nz, 3, 3]`` (Pa, tension-positive)
    and ``zone_data`` (the engine's keys, ``[nz]`` each) start it, with the host's ``depth`` and
    ``elevation``; ``rate`` (1/s) scales the strain rates; ``dt(material)`` is the macro step (s).
    """
    name: str
    make: Callable
    stress: np.ndarray
    zone_data: dict = field(default_factory=dict)
    rate: float = 1e-2
    dt: Callable = lambda material: 1e-3
    exact_restore: bool = True     # rule 7: restored = unbroken bit for bit (False: DEM, within round-off)
    required: tuple | None = None  # rule 1: the zone_data keys initialize needs (None: all of them)
    fail: Callable | None = None   # rules 9, 10: material -> the zones it broke (a worker killed, ...)
    lost: bool = False             # rule 10: what ``fail`` breaks, restore rebuilds (MaterialLost)
    rules: tuple | None = None     # names of the CHECKS that apply (None: all)
    marks: tuple = ()              # pytest marks of the case, e.g. ("yade",)
    probe_options: dict = field(default_factory=dict)

    @property
    def nz(self) -> int:
        return len(self.stress)

    def host_data(self, zones=slice(None)) -> dict:
        """What the host passes every ``initialize`` (rule 1): depth and elevation (m)."""
        depth = np.arange(self.nz) + 0.5
        return dict(depth=depth[zones], elevation=(10.0 - depth)[zones])

    @contextmanager
    def made(self):
        """A material of the case, not initialized, closed at the end."""
        material = self.make()
        try:
            yield material
        finally:
            material.close()

    @contextmanager
    def start(self, zone_data: dict | None = None, **extra):
        """An initialized material (``zone_data`` in place of the case's, ``extra`` keys added)."""
        with self.made() as material:
            data = {**(self.zone_data if zone_data is None else zone_data), **extra}
            material.initialize(self.stress, **self.host_data(), **data)
            yield material

    def rates(self) -> np.ndarray:
        """Zone-dependent strain rates ``[nz, 3, 3]`` (1/s): axial shortening, lateral extension, shear."""
        r = self.rate * (1 + 0.5 * np.arange(self.nz))
        d = np.zeros((self.nz, 3, 3))
        d[:, 0, 0] = d[:, 1, 1] = 0.5 * r
        d[:, 2, 2] = -r
        d[:, 0, 2] = d[:, 2, 0] = 0.1 * r
        return d

    def agree(self, a, b) -> bool:
        """Equal bit for bit, or within the round-off of a reloaded DEM scene (``exact_restore`` False)."""
        a, b = np.asarray(a), np.asarray(b)
        if self.exact_restore:
            return np.array_equal(a, b)
        return a.shape == b.shape and np.allclose(a, b, rtol=1e-6, atol=1e-6 * np.abs(b).max())


def _require(ok, what: str) -> None:
    if not ok:
        raise ConformanceError(what)


def _expect(error, patterns, call, what: str):
    """``call()`` must raise ``error`` whose message matches every regex of ``patterns``."""
    try:
        call()
    except error as exc:
        missing = [p for p in patterns if not re.search(p, str(exc), re.IGNORECASE)]
        _require(not missing, f"{what}: the {type(exc).__name__} does not name {missing}: {exc}")
        return exc
    except Exception as exc:
        raise ConformanceError(f"{what}: raised {type(exc).__name__} ({exc}), not {error.__name__}") from exc
    raise ConformanceError(f"{what}: no {error.__name__}")


def children(pid: int | None = None) -> set[int]:
    """Process ids of the children of ``pid`` (default: this process; Linux /proc, elsewhere none are seen)."""
    out = set()
    for f in glob.glob(f"/proc/{os.getpid() if pid is None else pid}/task/*/children"):
        try:
            with open(f) as fh:
                out |= {int(p) for p in fh.read().split()}
        except OSError:   # a thread that ended meanwhile
            pass
    return out


# ---- the checks, one per rule ------------------------------------------------------------------
def check_protocol(case: Case) -> bool:
    """The material has every method of :class:`Material`."""
    with case.start() as m:
        _require(isinstance(m, Material), f"{type(m).__name__} is not a Material (protocol.Material's methods)")
    return True


def check_rule_1(case: Case) -> bool:
    """Rule 1: initialize rejects a stress that is not ``[nz, 3, 3]`` (ValueError naming ``stress``),
    raises ValueError naming a needed zone-data key that is missing or NaN, and ignores a key it
    does not use (the steps bit for bit the same)."""
    with case.made() as m:
        _expect(ValueError, [r"stress"], lambda: m.initialize(np.zeros((case.nz, 3)), **case.host_data(),
                                                               **case.zone_data), "initialize with a stress [nz, 3]")
    needed = tuple(case.zone_data) if case.required is None else case.required
    for key in needed:
        without = {k: v for k, v in case.zone_data.items() if k != key}
        for data, how in ((without, "without"), ({**without, key: np.full(case.nz, np.nan)}, "with a NaN")):
            with case.made() as m:
                _expect(ValueError, [re.escape(key)], lambda: m.initialize(case.stress, **case.host_data(), **data),
                        f"initialize {how} {key!r}")
    with case.start() as plain, case.start(colour=np.zeros(case.nz)) as extra:
        d, dt = case.rates(), case.dt(plain)
        _require(np.array_equal(extra.step(d, dt), plain.step(d, dt)), "a zone-data key no engine uses ('colour') "
                 "changed the step")
    return True


def check_rule_2(case: Case) -> bool:
    """Rule 2: step starts from the committed state and commits its end (a second equal step gives
    another stress), and nothing outside ``state()`` steers it (a fresh material restored to it
    steps as the material does)."""
    with case.start() as m, case.start() as twin:
        d, dt = case.rates(), case.dt(m)
        first = m.step(d, dt)
        _require(not np.array_equal(first, m.step(d, dt)), "a second step gave the first's stress: step did not "
                 "commit its end state")
        twin.restore(m.state())
        _require(case.agree(twin.step(d, dt), m.step(d, dt)), "a fresh material restored to state() steps "
                 "unlike the material: state outside state() steers the step")
    return True


def check_rule_3(case: Case) -> bool:
    """Rule 3: dt = 0, < 0, NaN or inf raises ValueError naming ``dt``; a step after those is finite."""
    with case.start() as m:
        d, dt = case.rates(), case.dt(m)
        for bad in (0.0, -dt, np.nan, np.inf):
            _expect(ValueError, [r"\bdt\b"], lambda: m.step(d, bad), f"step with dt = {bad}")
        _require(np.all(np.isfinite(m.step(d, dt))), "the step after the rejected ones is not finite")
    return True


def check_rule_4(case: Case) -> bool:
    """Rule 4: strain_rate and spin not ``[nz, 3, 3]`` raise ValueError naming the argument and the
    shape; spin ``[nz, 3, 3]`` is a step."""
    nz = case.nz
    with case.start() as m:
        d, dt = case.rates(), case.dt(m)
        _expect(ValueError, [r"strain_rate", re.escape(str((nz + 1, 3, 3)))], lambda: m.step(np.zeros((nz + 1, 3, 3)), dt),
                f"step with a strain_rate [{nz + 1}, 3, 3]")
        _expect(ValueError, [r"spin", re.escape(str((nz, 3)))], lambda: m.step(d, dt, np.zeros((nz, 3))),
                f"step with a spin [{nz}, 3]")
        out = m.step(d, dt, np.zeros((nz, 3, 3)))
        _require(np.shape(out) == (nz, 3, 3), f"step with a spin returned the shape {np.shape(out)}")
    return True


def check_rule_5(case: Case) -> bool:
    """Rule 5: step returns a fresh float ``[nz, 3, 3]`` array: changing it changes nothing."""
    with case.start() as m:
        d, dt = case.rates(), case.dt(m)
        a = m.step(d, dt)
        _require(isinstance(a, np.ndarray) and a.shape == (case.nz, 3, 3) and a.dtype == float,
                 f"step returned {type(a).__name__} {np.shape(a)} {getattr(a, 'dtype', '')}, not float [nz, 3, 3]")
        a[:] = np.nan   # the caller's to change
        b = m.step(d, dt)
        _require(np.all(np.isfinite(b)) and not np.shares_memory(a, b), "changing a step's result changed the "
                 "material (or the next result is the same array)")
    return True


def check_rule_6(case: Case) -> bool:
    """Rule 6: moduli() gives fresh ``[nz]`` arrays, > 0 and finite, after initialize, step and restore."""
    with case.start() as m:
        for after in ("initialize", "step", "restore"):
            if after == "step":
                m.step(case.rates(), case.dt(m))
            elif after == "restore":
                m.restore(m.state())
            K, G = m.moduli()
            _require(np.shape(K) == np.shape(G) == (case.nz,), f"moduli after {after}: shapes {np.shape(K)}, "
                     f"{np.shape(G)}, not [nz]")
            _require(np.all(K > 0) and np.all(G > 0) and np.all(np.isfinite(K) & np.isfinite(G)),
                     f"moduli after {after}: not all finite and > 0 Pa: K {K}, G {G}")
            K[:], G[:] = -1.0, -1.0
            K, G = m.moduli()
            _require(np.all(K > 0) and np.all(G > 0), f"moduli after {after}: changing the result changed the material")
    return True


def check_rule_7(case: Case) -> bool:
    """Rule 7: state() gives copies; restore(state) continues deterministically (the same steps
    twice, bit for bit) and as the unbroken run (``Case.agree``); a state of another zone count
    raises ValueError."""
    with case.start() as m:
        d, dt = case.rates(), case.dt(m)
        m.step(d, dt)
        saved, again = m.state(), m.state()
        shared = [k for k in saved if np.shares_memory(saved[k], again[k])]
        _require(not shared, f"state() returns the material's own arrays (not copies): {shared}")
        live = np.array([m.step(d, dt) for _ in range(3)])
        runs = []
        for _ in range(2):
            m.restore(saved)
            runs.append(np.array([m.step(d, dt) for _ in range(3)]))
        _require(np.array_equal(*runs), "two restores of one state continue differently")
        _require(case.agree(live, runs[0]), "the restored run differs from the unbroken one")
        with case.made() as other:
            one = slice(0, 1)
            other.initialize(case.stress[one], **case.host_data(one), **{k: v[one] for k, v in case.zone_data.items()})
            _expect(ValueError, [], lambda: m.restore(other.state()), "restore of a state of 1 zone")
    return True


def check_rule_8(case: Case) -> bool:
    """Rule 8: close() ends every process the material started, and a second close() is harmless."""
    before = children()
    with case.start() as m:
        m.step(case.rates(), case.dt(m))
        for call in ("first", "second"):
            m.close()
            left = children() - before
            _require(not left, f"after the {call} close() the processes {sorted(left)} still run")
    return True


def check_rule_9(case: Case) -> bool:
    """Rule 9: a bad dt raises ValueError naming ``dt`` and the value; after ``case.fail`` (a failure
    of the engine itself) step raises a RuntimeError naming the zones concerned."""
    with case.start() as m:
        d = case.rates()
        for bad, value in ((-1.0, r"-1"), (np.nan, r"nan")):
            _expect(ValueError, [r"\bdt\b", value], lambda: m.step(d, bad), f"step with dt = {bad}")
    if case.fail is None:
        return False
    with case.start() as m:
        dt = case.dt(m)
        m.step(d, dt)
        zones = [int(z) for z in case.fail(m)]
        _require(zones, "case.fail broke no zone")
        _expect(RuntimeError, [r"\bzones?\b"] + [rf"\b{z}\b" for z in zones], lambda: m.step(d, dt),
                f"step after a failure of zones {zones}")
    return True


def check_rule_10(case: Case) -> bool:
    """Rule 10: after ``case.fail`` (``case.lost``) step raises MaterialLost, and restore(state) of
    an earlier state() continues as before the loss, bit for bit."""
    if case.fail is None or not case.lost:
        return False
    with case.start() as m:
        d, dt = case.rates(), case.dt(m)
        m.step(d, dt)
        saved = m.state()
        m.restore(saved)
        before = np.array([m.step(d, dt) for _ in range(3)])
        case.fail(m)
        _expect(MaterialLost, [], lambda: m.step(d, dt), "step after a loss")
        m.restore(saved)
        after = np.array([m.step(d, dt) for _ in range(3)])
        _require(np.array_equal(before, after), "restore after a loss does not continue as before it")
    return True


def check_capabilities(case: Case) -> bool:
    """The optional capabilities the material has keep their protocols' shapes."""
    nz = case.nz
    with case.start() as m:
        m.step(case.rates(), case.dt(m))
        if isinstance(m, Diagnostics):
            bad = {k: np.shape(v) for k, v in m.diagnostics().items() if np.shape(v)[:1] != (nz,)}
            _require(not bad, f"diagnostics not [nz, ...]: {bad}")
        if isinstance(m, NominalCost):
            _require(m.nominal_step_seconds() >= 0.0, "nominal_step_seconds() < 0")
        if isinstance(m, Timing):
            t = m.timing()
            _require(t["step_wall"] > 0 and len(t["worker_busy"]) >= 1, f"timing() after a step: {t}")
        if isinstance(m, Provenance):
            _require(len(m.provenance()) == nz, "provenance() not one entry per zone")
        if isinstance(m, Probe):
            tangent = m.probe(np.diag([0.0, 0.0, -1.0]), **case.probe_options)
            _require(np.shape(tangent) == (nz, 3, 3) and np.all(np.isfinite(tangent)), "probe() not finite [nz, 3, 3]")
    return True


CHECKS: dict[str, Callable[[Case], bool]] = {
    "protocol": check_protocol, "rule1": check_rule_1, "rule2": check_rule_2, "rule3": check_rule_3,
    "rule4": check_rule_4, "rule5": check_rule_5, "rule6": check_rule_6, "rule7": check_rule_7,
    "rule8": check_rule_8, "rule9": check_rule_9, "rule10": check_rule_10, "capabilities": check_capabilities}


def pairs(cases) -> list[tuple[Case, str]]:
    """(case, check name) for every check that applies to each case (``Case.rules``)."""
    return [(c, name) for c in cases for name in CHECKS if c.rules is None or name in c.rules]


def check_case(case: Case, names=None) -> dict[str, bool]:
    """Run the checks ``names`` (None: all that apply) on ``case`` -> name: checked (False: does not
    apply); ConformanceError naming the case and the check at the first failure."""
    out = {}
    for name in names or [n for c, n in pairs([case])]:
        try:
            out[name] = CHECKS[name](case)
        except Exception as exc:
            why = str(exc) if isinstance(exc, ConformanceError) else f"{type(exc).__name__}: {exc}"
            raise ConformanceError(f"{case.name} {name}: {why}") from exc
    return out


def check_engine(engine) -> dict[str, dict[str, bool]]:
    """Every check on every case of ``engine.conformance_cases()`` -> case name: check_case's dict."""
    cases = list(getattr(engine, "conformance_cases", lambda: [])())
    _require(cases, f"{type(engine).__name__} supplies no conformance case (conformance_cases())")
    return {c.name: check_case(c) for c in cases}
