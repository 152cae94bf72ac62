"""One element-test driver for every ``Material`` (one material point, mixed stress/strain control).

A test is data (:class:`ElementTest`); :func:`control` turns it into a linear control law
(strain-driven triaxial: sigma_xx and sigma_yy each held; stress-driven cyclic triaxial with a Biot
modulus: axisymmetric, eps_xx = eps_yy and the mean lateral total stress held, since the secant servo
over-corrects the elastic xx-yy mode otherwise)
  strain increment  d_eps = b * drive + A x,   rows  C sigma_total(after the step) = target,
with x the unknown strain components solved each step by a *predictor*: a tangent (the engine's
elastic ``moduli()`` in strain-driven tests, an isotropic secant learnt from the observed response
in stress-driven ones) plus the part of the last step's response that tangent did not explain
(for independently held lateral stresses only its mean part, see :class:`Servo`), forgotten at every load
reversal. Nothing is re-tried, so engines that cannot undo a step (DEM)
work unchanged; the stress error left by a step is fed back into the next target. The achieved
error is reported (``servo_error`` = max |C sigma - target| / p'0 over the run).

Signs: arrays tension-positive; reports compression-positive through :mod:`fvm.material.measures`.
Undrained: ``isochoric`` (tr d_eps = 0 kinematically; the pore pressure is what keeps the held
total stress constant) or ``biot`` (du = -M alpha d eps_v, total = sigma' - alpha u I).
"""
from __future__ import annotations

import csv
import json
from dataclasses import asdict, dataclass, field

import numpy as np

from ..material import measures as ms

VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
QROW = np.array([0.5, 0.5, -1, 0, 0, 0.])  # q = (s_xx + s_yy)/2 - s_zz of a tension-positive Voigt stress
ONE = np.array([1, 1, 1, 0, 0, 0.])        # the Voigt identity
KINDS = ("triaxial", "cyclic_triaxial", "simple_shear", "hold", "creep")
DRAINAGE = ("drained", "isochoric", "biot")
OVERSHOOT = 0.04   # cyclic: largest q beyond +-amp a step may reach, as a fraction of amp
GAIN_MIN = 1.0 / 64   # cyclic: least servo gain (halved on each sign-alternating error, see Servo)
SECANT_MEMORY = 0.5   # cyclic: weight of the past steps in the learnt shear secant, per step
LAG_RIDGE = 0.1       # lag servo: ridge on the lagged modulus, relative to the weighted e.e
LAG_MIN_CONDITION = 0.1   # lag servo: least det / (a11 a22) of the fit's normal equations to use it
UNFED_MEMORY = 0.8    # weight of the past steps in the unfed mode's response ratio, per step
UNFED_GAIN_MAX = 8.0  # largest gain on the unfed mode's correction
UNFED_FLOOR = 1e-4    # least predicted response of the unfed mode (/ p'0) the gain is learnt from
COLUMNS = ("time", "eps_a", "eps_v", "gamma", "q", "p", "tau", "pore_pressure", "cycle")


@dataclass
class ElementTest:
    """Specification of one element test (SI units, compression-positive inputs).

    kind: 'triaxial' (strain-controlled axial along z, compression if direction=+1, extension -1),
          'cyclic_triaxial' (stress-controlled q = q_static +- 2 CSR p'0), 'simple_shear'
          (strain-controlled gamma_xz, eps_xx = eps_yy = 0, sigma_zz held), 'hold' (at rest for
          max_steps steps: eps_zz = 0, eps_xx = eps_yy and the mean lateral total stress held;
          isochoric: no strain at all), 'creep' (at rest under held total stresses for max_steps
          steps: sigma_zz and the mean lateral one held, eps_xx = eps_yy; a zone of a column at rest,
          whose weight and neighbours fix its total stresses).
    drainage: 'drained', 'isochoric' (undrained, constant volume) or 'biot' (biot_modulus, biot_alpha).
    Start: p0 (Pa) and K0 = sigma_h/sigma_v (1 = isotropic): sigma_v = 3 p0 / (1 + 2 K0).
    """
    kind: str = "triaxial"
    drainage: str = "drained"
    p0: float = 100e3
    K0: float = 1.0
    direction: int = 1
    max_strain: float = 0.2            # |eps_a| (triaxial) or |gamma| (simple shear) to stop at
    strain_increment: float = 1e-4     # per step (axial strain or gamma)
    dt: float = 1.0                    # s per step (strain rate = increment / dt)
    csr: float = 0.15                  # cyclic: q amplitude = 2 CSR p0
    stress_increment: float = 2e-3     # cyclic: |dq| per step / p0
    target_da: float = 0.05            # cyclic: stop at this double-amplitude axial strain
    max_cycles: float = 50.0
    max_steps: int = 2_000_000
    strain_cap: float = 2e-3           # max |d eps| per step the servo may ask for
    feedforward: float = 1.0           # weight of the unexplained response fed forward
    lag_servo: bool = False            # cyclic: fit and invert a lagged shear response (see Servo)
    biot_modulus: float = 2.2e9 / 0.4  # Pa (water 2.2 GPa / porosity 0.4)
    biot_alpha: float = 1.0
    record_every: int = 1
    zone_data: dict = field(default_factory=dict)
    name: str = ""

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"kind: must be one of {KINDS}, got {self.kind!r}")
        if self.drainage not in DRAINAGE:
            raise ValueError(f"drainage: must be one of {DRAINAGE}, got {self.drainage!r}")
        for name in ("p0", "K0", "max_strain", "strain_increment", "dt", "stress_increment",
                     "target_da", "max_cycles", "strain_cap", "biot_modulus", "biot_alpha"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        if self.direction not in (1, -1):
            raise ValueError(f"direction: must be +1 (compression) or -1 (extension), got {self.direction}")
        if self.kind == "cyclic_triaxial" and not 0 < self.csr < 1.5:
            raise ValueError(f"csr: must be in (0, 1.5), got {self.csr}")

    def initial_stress(self) -> np.ndarray:
        sv = 3.0 * self.p0 / (1.0 + 2.0 * self.K0)
        return ms.from_principal(self.K0 * sv, self.K0 * sv, sv)[None]


@dataclass
class Control:
    b: np.ndarray          # [6] strain increment per unit drive
    A: np.ndarray          # [6, k] unknown strain directions
    C: np.ndarray          # [k, 6] total-stress rows that are held / driven
    drive: float           # drive per step
    feed: np.ndarray | None = None   # [k, k] projector of the response fed forward (None: all of it)


def control(spec: ElementTest) -> Control:
    """The linear control law of a test (see module docstring)."""
    e = np.eye(6)
    d = spec.strain_increment
    lat = e[0] + e[1]                          # axisymmetric: eps_xx = eps_yy, mean lateral stress held

    qrow = QROW
    if spec.kind == "triaxial":
        if spec.drainage == "isochoric":
            return Control(np.array([0.5, 0.5, -1, 0, 0, 0.]) * spec.direction, np.zeros((6, 0)), np.zeros((0, 6)), d)
        # sigma_xx, sigma_yy each held; only their mean's unexplained response is fed forward (see Servo)
        return Control(-e[2] * spec.direction, e[:, [0, 1]], e[[0, 1]], d, np.full((2, 2), 0.5))
    if spec.kind == "hold":
        if spec.drainage == "isochoric":
            return Control(np.zeros(6), np.zeros((6, 0)), np.zeros((0, 6)), 0.0)
        return Control(np.zeros(6), lat[:, None], 0.5 * lat[None], 0.0)
    if spec.kind == "creep":
        if spec.drainage == "isochoric":
            raise ValueError("drainage: a creep test holds stresses; use 'drained' or 'biot', not 'isochoric'")
        return Control(np.zeros(6), np.array([lat, e[2]]).T, np.array([0.5 * lat, e[2]]), 0.0)
    if spec.kind == "cyclic_triaxial":
        if spec.drainage == "isochoric":
            return Control(np.zeros(6), qrow[:, None], qrow[None], 0.0)
        return Control(np.zeros(6), np.array([lat, e[2]]).T, np.array([0.5 * lat, qrow]), 0.0)
    # simple shear, shear in xz
    if spec.drainage == "isochoric":
        return Control(0.5 * e[4], np.zeros((6, 0)), np.zeros((0, 6)), d)
    return Control(0.5 * e[4], e[:, [2]], e[[2]], d)


def learn_unfed_gain(feed: np.ndarray, predicted: np.ndarray, observed: np.ndarray, fit: np.ndarray, scale: float):
    """The gain on the mode the servo does not feed forward (the held lateral stresses' difference):
    the tangent from ``moduli()`` (an affine upper bound for a DEM REV) over-predicts that mode's
    response to its own strain, so its error decays slowly; a dense 300-sphere REV past its peak
    kept sigma_xx and sigma_yy 8 kPa apart for tens of steps at 100 kPa (issue 22). The ratio
    rho of observed to predicted response is fitted by least squares with memory UNFED_MEMORY
    (``fit``: [sum o.p, sum p.p]) over the steps whose predicted response exceeds UNFED_FLOOR x
    ``scale`` (Pa; p'0): an axisymmetric continuum test has this mode at round-off only, which must
    not be amplified (issue 12). The gain is 1 / rho within [1, UNFED_GAIN_MAX], exactly 1 for an
    engine whose response the tangent predicts or under-predicts. -> (gain, fit)."""
    unfed = np.eye(len(feed)) - feed
    p, o = unfed @ predicted, unfed @ observed
    if np.abs(p).max() > UNFED_FLOOR * scale:
        fit = UNFED_MEMORY * fit + np.array([float(o @ p), float(p @ p)])
    if fit[1] <= 0.0 or fit[0] >= fit[1]:
        return 1.0, fit
    return min(UNFED_GAIN_MAX, fit[1] / max(fit[0], fit[1] / UNFED_GAIN_MAX)), fit


def to_voigt(t: np.ndarray) -> np.ndarray:
    return np.array([t[i, j] for i, j in VOIGT])


def from_voigt(v: np.ndarray) -> np.ndarray:
    t = np.zeros((3, 3))
    for k, (i, j) in enumerate(VOIGT):
        t[i, j] = t[j, i] = v[k]
    return t


def elastic_tangent(K: float, G: float) -> np.ndarray:
    """Voigt stiffness (tensor shear strains): d sigma = T d eps, Pa."""
    T = np.zeros((6, 6))
    T[:3, :3] = K - 2.0 * G / 3.0
    T[:3, :3] += np.eye(3) * 2.0 * G
    T[3:, 3:] = np.eye(3) * 2.0 * G
    return T


@dataclass
class ElementResult:
    """Time histories (compression-positive reports) and the full tensors (tension-positive)."""
    time: np.ndarray
    eps_a: np.ndarray
    eps_v: np.ndarray
    gamma: np.ndarray
    q: np.ndarray
    p: np.ndarray
    tau: np.ndarray
    pore_pressure: np.ndarray
    cycle: np.ndarray
    stress: np.ndarray
    strain: np.ndarray
    spec: dict
    engine: str = ""
    servo_error: float = 0.0
    overshoot: float = 0.0     # cyclic: max (|q - q_static| - amp) / amp over the run
    events: dict = field(default_factory=dict)

    def columns(self) -> dict[str, np.ndarray]:
        out = {c: getattr(self, c) for c in COLUMNS}
        for i, j in [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]:
            ax = "xyz"
            out[f"stress_{ax[i]}{ax[j]}"] = self.stress[:, i, j]
        for i, j in [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]:
            ax = "xyz"
            out[f"strain_{ax[i]}{ax[j]}"] = self.strain[:, i, j]
        return out


class Drainage:
    """The pore water: 'drained' (none), 'isochoric' (the excess pore pressure is what holds the lateral,
    in simple shear the vertical, total stress while the volume is fixed kinematically by the control law)
    or 'biot' (du = -M alpha d eps_v, total = sigma' - alpha u I)."""

    def __init__(self, spec: ElementTest, sig0: np.ndarray):
        self.spec, self.sig0 = spec, sig0
        self.biot = spec.drainage == "biot"
        self.a2M = spec.biot_alpha ** 2 * spec.biot_modulus if self.biot else 0.0   # alpha^2 M: the water's stiffness

    def total(self, s: np.ndarray, u: float) -> np.ndarray:
        """Voigt total stress, tension positive, of effective stress ``s`` and pore pressure ``u``."""
        v = to_voigt(s)
        return v - self.spec.biot_alpha * u * ONE if self.biot else v

    def stepped(self, u: float, de_t: np.ndarray) -> float:
        """The pore pressure after a strain increment (Biot)."""
        return u - self.spec.biot_modulus * self.spec.biot_alpha * float(np.trace(de_t)) if self.biot else u

    def settled(self, u: float, sig: np.ndarray) -> float:
        """The pore pressure that holds the total stress of an isochoric test at effective stress ``sig``."""
        if self.spec.drainage != "isochoric":
            return u
        ax = 2 if self.spec.kind == "simple_shear" else 0
        return float(sig[ax, ax] - self.sig0[ax, ax])


class StrainControlled:
    """Triaxial (axial strain) or simple shear (gamma_xz) driven at ``strain_increment`` per step, stopped
    at ``max_strain``; the held stress rows keep their initial values."""
    phase, overshoot, dq = 0.0, 0.0, 0.0

    def __init__(self, spec: ElementTest, sig0: np.ndarray, held: np.ndarray):
        self.spec, self.target, self.events = spec, held.copy(), {}

    def advance(self, sig: np.ndarray) -> bool:
        """Set this step's target; True at a load reversal (the servo forgets what it learnt)."""
        return False

    def limit(self, material, de: np.ndarray, scale: float, sig: np.ndarray) -> float:
        """The step's scale factor, reduced where this loading needs it."""
        return scale

    def done(self, sig: np.ndarray, eps: np.ndarray, progress) -> bool:
        strain = abs(float(ms.axial_strain(eps))) if self.spec.kind == "triaxial" else abs(float(ms.shear_strain(eps)))
        return strain >= self.spec.max_strain - 1e-12


class AtRest(StrainControlled):
    """Hold or creep: no drive, the held rows at their initial values for ``max_steps`` steps."""

    def done(self, sig, eps, progress) -> bool:
        return False


class StressCycles:
    """Cyclic triaxial, stress-controlled: the q target ramps by dq = stress_increment p'0 per step between
    q_static +- 2 CSR p'0 and reverses within 2 % of a limit; no step may carry q past a limit by more than
    OVERSHOOT of the amplitude. Records the cycles to the liquefaction events; stops at ``target_da``
    (double amplitude of eps_a) or ``max_cycles``."""

    def __init__(self, spec: ElementTest, sig0: np.ndarray, held: np.ndarray):
        self.spec, self.held = spec, held
        self.q_static = float(ms.triaxial_deviator(sig0)[0])
        self.amp = 2.0 * spec.csr * spec.p0
        self.dq = spec.stress_increment * spec.p0
        self.qdir, self.q_t, self.phase = 1.0, self.q_static, 0.0
        self.hc_ext = [0.0, 0.0, 0.0, 0.0]   # (cur max, cur min, prev max, prev min) of eps_a
        self.K_max = self.G_max = self.overshoot = 0.0
        self.target, self.events = held.copy(), {}

    def advance(self, sig: np.ndarray) -> bool:
        """Advance the q target, reversing at +-amp; True at a reversal."""
        reset = False
        q_new = self.q_t + self.qdir * self.dq
        lim = self.q_static + self.qdir * self.amp
        if self.qdir * (q_new - lim) >= 0.0:
            q_new = lim
        q_now = float(ms.triaxial_deviator(sig))
        if self.q_t == lim and abs(q_now - lim) <= 0.02 * self.amp:
            self.qdir = -self.qdir
            reset = True
            self.hc_ext[2:] = self.hc_ext[:2]
            # the new target starts from q as it is: from the limit it would first drive q on towards the
            # old limit (reversal happens within 2 % of it), with the stiff secant of a reset, and q
            # overshot there (issue 14)
            q_new = q_now + self.qdir * self.dq
        self.phase += abs(q_new - self.q_t) / (4.0 * self.amp)
        self.q_t = q_new
        self.target = self.held.copy()
        self.target[-1] = self.q_t   # row [0.5, 0.5, -1] of the tension-positive total stress is q
        return reset

    def limit(self, material, de: np.ndarray, scale: float, sig: np.ndarray) -> float:
        """No step may carry q past its limit by more than OVERSHOOT amp, even if elastic with the stiffest
        moduli seen so far: a liquefied DEM REV reports the moduli of its few contacts, and its network
        re-forms within a step as it dilates."""
        K_el, G_el = (float(v[0]) for v in material.moduli())
        self.K_max, self.G_max = max(self.K_max, K_el), max(self.G_max, G_el)
        dq_elastic = float(QROW @ elastic_tangent(self.K_max, self.G_max) @ de) * scale
        side = 1.0 if dq_elastic > 0 else -1.0     # towards either limit
        room = side * (self.q_static + side * self.amp - float(ms.triaxial_deviator(sig))) + OVERSHOOT * self.amp
        if side * dq_elastic > room > 0:
            scale *= room / (side * dq_elastic)
        return scale

    def done(self, sig: np.ndarray, eps: np.ndarray, progress) -> bool:
        e_a = float(ms.axial_strain(eps))
        self.hc_ext[0] = max(self.hc_ext[0], e_a)
        self.hc_ext[1] = min(self.hc_ext[1], e_a)
        pn = float(ms.mean_stress(sig))
        self.overshoot = max(self.overshoot, (abs(float(ms.triaxial_deviator(sig)) - self.q_static) - self.amp) / self.amp)
        da = max(self.hc_ext[0], self.hc_ext[2]) - min(self.hc_ext[1], self.hc_ext[3])
        self._events(pn, e_a, da)
        if progress is not None:
            progress(self.phase, f"p'/p'0 {pn / self.spec.p0:.3f}, double amplitude {da:.2%}")
        return da >= self.spec.target_da or self.phase >= self.spec.max_cycles

    def _events(self, pn: float, e_a: float, da: float) -> None:
        """Cycles to p' < 5 % p'0, to double amplitudes 1, 2, 5, 9 % and to single amplitude 9 %."""
        ev = self.events
        if "N_liquefaction" not in ev and pn < 0.05 * self.spec.p0:
            ev["N_liquefaction"] = self.phase
        for lvl in (0.01, 0.02, 0.05, 0.09):
            key = f"N_DA_{lvl:g}"
            if key not in ev and da >= lvl:
                ev[key] = self.phase
        if "N_SA_0.09" not in ev and abs(e_a) >= 0.09:
            ev["N_SA_0.09"] = self.phase


LOADINGS = {"triaxial": StrainControlled, "simple_shear": StrainControlled, "hold": AtRest, "creep": AtRest,
            "cyclic_triaxial": StressCycles}


class Servo:
    """The predictor of the unknown strain components x (module docstring): x solves
    J x = target - C sigma_total - c - (the response still expected), with J a tangent: the engine's elastic
    ``moduli()`` in strain-driven tests, an isotropic secant (Ks, Gs) learnt from the observed response in
    stress-driven ones. What a step's response leaves unexplained is fed forward to the next (for two
    independently held lateral stresses only its mean); everything learnt is forgotten at a load reversal.
    ``lag_servo`` (cyclic) fits ds = 2 G0 de + 2 G1 de_prev instead and subtracts the lagged part; without
    it a cyclic q error that rings from step to step halves the gain."""

    def __init__(self, material, spec: ElementTest, ctl: Control, pores: Drainage):
        self.material, self.spec, self.ctl, self.pores = material, spec, ctl, pores
        self.k = ctl.A.shape[1]
        cyc = spec.kind == "cyclic_triaxial"
        self.memory = SECANT_MEMORY if cyc else 0.0   # weight of the past steps in the learnt secant
        self.lag = cyc and spec.lag_servo
        self.guard = cyc and not spec.lag_servo        # the ringing guard on the gain
        self.gain, self.err_prev, self.error = 1.0, 0.0, 0.0   # gain, last step's q error (Pa), max error / p'0
        self.dev_prev = np.zeros((3, 3))   # lag servo: the last step's deviatoric strain increment
        self.lag_sums = np.zeros(5)        # lag servo: weighted e.e, e.e', e'.e', s.e, s.e'
        self.G_lag = 0.0                   # lag servo: the lagged shear modulus (Pa), <= 0 relaxes

    def restart(self) -> None:
        """Forget what was learnt (first step, load reversal); the secant starts from ``moduli()``."""
        self.sec_num = self.sec_den = 0.0
        self.unfed_gain, self.unfed_fit = 1.0, np.zeros(2)
        self.lag_sums[:] = 0.0
        self.G_lag = 0.0
        self.unexplained = np.zeros(self.k)
        self.Ks, self.Gs = (float(v[0]) for v in self.material.moduli())

    def tangent(self, K: float, G: float) -> np.ndarray:
        """Voigt stiffness of the skeleton (K, G) and the pore water, on total stress."""
        return elastic_tangent(K, G) + self.pores.a2M * np.outer(ONE, ONE)

    def predict(self, sig: np.ndarray, u: float, target: np.ndarray, b: np.ndarray, restart: bool) -> np.ndarray:
        """x for this step (before the gain and the strain cap)."""
        if not self.k:
            return np.zeros(0)
        ctl = self.ctl
        self.y_now = ctl.C @ self.pores.total(sig, u)
        K, G = (float(v[0]) for v in self.material.moduli())
        Tt = self.tangent(K, G)
        J_el, c_el = ctl.C @ Tt @ ctl.A, ctl.C @ Tt @ b
        if restart:
            self.restart()
        if ctl.drive != 0.0:   # strain-driven: elastic tangent
            self.J, self.c = J_el, c_el
        else:                  # stress-driven: isotropic secant tangent (Ks, Gs) learnt below
            self.J = ctl.C @ self.tangent(self.Ks, self.Gs) @ ctl.A
            self.c = np.zeros(self.k)
        wanted = target - self.y_now - self.c - self.pending()
        if ctl.feed is not None:   # the unfed mode's correction, scaled up by its learnt gain
            wanted = ctl.feed @ wanted + self.unfed_gain * (wanted - ctl.feed @ wanted)
        return np.linalg.solve(self.J, wanted)

    def pending(self) -> np.ndarray:
        """The response expected from past steps. The last step's unexplained response is fed forward,
        projected by ctl.feed: for two independently held lateral stresses only its mean. Their difference
        is a mode that the yield surface relaxes by itself; fed back into itself it grew step by step from
        round-off, with a factor -1.11 at a relaxation of 0.58 per step, and the result depended on the
        CPU's BLAS kernel (issue 12); left to the proportional correction it decays by the relaxation
        factor. The lag servo: the response still to come from the last step replaces it."""
        if self.lag:
            return self.ctl.C @ to_voigt(2.0 * self.G_lag * self.dev_prev)
        feed = self.unexplained if self.ctl.feed is None else self.ctl.feed @ self.unexplained
        return self.spec.feedforward * feed

    def learn(self, sig: np.ndarray, sig_new: np.ndarray, u_new: float, de_t: np.ndarray, x: np.ndarray,
              scale: float) -> None:
        """Learn from the step just taken (x and the prediction scaled by ``scale``)."""
        if not self.k:
            return
        ctl = self.ctl
        dy = ctl.C @ self.pores.total(sig_new, u_new) - self.y_now
        self.unexplained = dy - self.J @ x - scale * self.c
        if ctl.feed is not None:
            self.unfed_gain, self.unfed_fit = learn_unfed_gain(ctl.feed, self.J @ x, dy - scale * self.c,
                                                               self.unfed_fit, self.spec.p0)
        if ctl.drive == 0.0:
            self.learn_secant(sig_new - sig, de_t)

    def learn_secant(self, ds_t: np.ndarray, de_t: np.ndarray) -> None:
        """Observed secant moduli (Ks, Gs), bounded by the elastic ones."""
        K_el, G_el = (float(v[0]) for v in self.material.moduli())
        dev_e = de_t - np.trace(de_t) / 3.0 * np.eye(3)
        ee = float(np.sum(dev_e * dev_e))
        if ee > 0:
            # cyclic: least squares over the recent steps, not the last one alone (memory 0): a wall REV's
            # stress lags its strain (about half of a step's response relaxes in the next), so a small step
            # after a larger one saw a secant near zero or negative, and the next step jumped by the strain cap
            dev_s = ds_t - np.trace(ds_t) / 3.0 * np.eye(3)
            self.sec_num = self.memory * self.sec_num + float(np.sum(dev_s * dev_e))
            self.sec_den = self.memory * self.sec_den + ee
            self.Gs = min(max(self.sec_num / (2 * self.sec_den), 1e-6 * G_el), 2.0 * G_el)
            if self.lag:
                self.learn_lag(ee, dev_e, dev_s, G_el)
            self.dev_prev = dev_e
        dv = float(np.trace(de_t))
        if abs(dv) > 1e-14 and self.pores.a2M == 0.0:  # with a Biot modulus dv is tiny and noisy
            self.Ks = min(max(float(np.trace(ds_t)) / 3.0 / dv, 1e-6 * K_el), 2.0 * K_el)

    def learn_lag(self, ee: float, dev_e: np.ndarray, dev_s: np.ndarray, G_el: float) -> None:
        """ds = 2 G0 de + 2 G1 de_prev by weighted least squares (ridge on G1, which is unidentifiable when
        the increments repeat: only G0 + G1 is seen then)."""
        prev = self.dev_prev
        self.lag_sums[:] = self.memory * self.lag_sums + [ee, float(np.sum(dev_e * prev)), float(np.sum(prev * prev)),
                                                          float(np.sum(dev_s * dev_e)), float(np.sum(dev_s * prev))]
        a11, a12, a22, b1, b2 = self.lag_sums
        ridge = LAG_RIDGE * a11
        det = a11 * (a22 + ridge) - a12 * a12
        if det > LAG_MIN_CONDITION * a11 * (a22 + ridge):   # else the plain secant
            g0 = (b1 * (a22 + ridge) - a12 * b2) / det
            g1 = (a11 * b2 - a12 * b1) / det
            # the immediate modulus is at least the relaxed (plain) secant: G1 <= 0
            self.Gs = min(max(0.5 * g0, self.Gs), 2.0 * G_el)
            self.G_lag = min(max(0.5 * g1, -self.Gs), 0.0)
        else:
            self.G_lag = 0.0

    def check(self, sv: np.ndarray, target: np.ndarray, dq: float) -> None:
        """The error left by the step (total Voigt stress ``sv``), and the ringing guard: a q error that
        changes sign from step to step and exceeds the target's own step is the servo ringing: a response
        that lags its strain (a wall REV's stress relaxes by about half in the next step) taught it a secant
        near zero; halve the gain, recover it once quiet (the lag servo models the lag instead, at gain 1)."""
        if self.k:
            self.error = max(self.error, float(np.abs(self.ctl.C @ sv - target).max()) / self.spec.p0)
        if self.guard:
            e_q = float(self.ctl.C[-1] @ sv - target[-1])
            ringing = e_q * self.err_prev < 0 and min(abs(e_q), abs(self.err_prev)) > dq
            self.gain = max(0.5 * self.gain, GAIN_MIN) if ringing else min(1.0, 1.25 * self.gain)
            self.err_prev = e_q


@dataclass
class Point:
    """The material point's state: effective stress and strain (tension positive), excess pore pressure
    (compression positive), time."""
    sig: np.ndarray
    eps: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    u: float = 0.0
    t: float = 0.0


class Recorder:
    """The time histories of an element test."""

    def __init__(self):
        self.rec = {c: [] for c in COLUMNS}
        self.stress, self.strain = [], []

    def __call__(self, pt: Point, phase: float) -> None:
        rec, sig, eps = self.rec, pt.sig, pt.eps
        rec["time"].append(pt.t)
        rec["eps_a"].append(float(ms.axial_strain(eps)))
        rec["eps_v"].append(float(ms.volumetric_strain(eps)))
        rec["gamma"].append(float(ms.shear_strain(eps)))
        rec["q"].append(float(ms.triaxial_deviator(sig)))
        rec["p"].append(float(ms.mean_stress(sig)))
        rec["tau"].append(float(sig[0, 2]))
        rec["pore_pressure"].append(pt.u)
        rec["cycle"].append(phase)
        self.stress.append(sig.copy())
        self.strain.append(eps.copy())

    def result(self, spec: ElementTest, engine: str, servo: Servo, loading) -> ElementResult:
        arr = {c: np.asarray(v, float) for c, v in self.rec.items()}
        sd = asdict(spec)
        sd["zone_data"] = {kk: np.asarray(vv).tolist() for kk, vv in spec.zone_data.items()}
        return ElementResult(**arr, stress=np.array(self.stress), strain=np.array(self.strain), spec=sd,
                             engine=engine, servo_error=servo.error, overshoot=loading.overshoot,
                             events=loading.events)


def run(material, spec: ElementTest, engine: str = "", progress=None) -> ElementResult:
    """Run ``spec`` on a Material (only the protocol is used). Returns an ElementResult.
    ``progress(done, extra)``, if given, is called after every step of a cyclic test with the
    cycles done and a text giving p'/p'0 (e.g. `fvm.app.progress.Progress` over ``max_cycles``)."""
    sig0 = spec.initial_stress()
    material.initialize(sig0.copy(), **spec.zone_data)
    ctl = control(spec)
    pores = Drainage(spec, sig0[0])
    pt = Point(sig0[0].copy())
    loading = LOADINGS[spec.kind](spec, sig0, ctl.C @ to_voigt(pt.sig))   # held: the initial total stress rows
    servo = Servo(material, spec, ctl, pores)
    record = Recorder()
    record(pt, loading.phase)
    for it in range(1, spec.max_steps + 1):
        reset = loading.advance(pt.sig)
        step(material, spec, pt, loading, servo, restart=reset or it == 1)
        if it % spec.record_every == 0:
            record(pt, loading.phase)
        if loading.done(pt.sig, pt.eps, progress):
            break
    if it % spec.record_every:
        record(pt, loading.phase)
    return record.result(spec, engine or type(material).__name__, servo, loading)


def step(material, spec: ElementTest, pt: Point, loading, servo: Servo, restart: bool) -> None:
    """One step of the test: the servo's strain increment, capped at ``strain_cap`` and by the loading,
    applied to the material; ``pt`` advanced."""
    ctl, pores = servo.ctl, servo.pores
    b = ctl.b * ctl.drive
    x = servo.predict(pt.sig, pt.u, loading.target, b, restart)
    x *= servo.gain
    de = b + ctl.A @ x
    nrm = np.linalg.norm(de)
    scale = min(1.0, spec.strain_cap / nrm) if nrm > 0 else 1.0
    scale = loading.limit(material, de, scale, pt.sig)
    de *= scale
    x *= scale
    de_t = from_voigt(de)
    sig_new = material.step((de_t / spec.dt)[None], spec.dt)[0]
    u_new = pores.stepped(pt.u, de_t)
    servo.learn(pt.sig, sig_new, u_new, de_t, x, scale)
    pt.u, pt.sig, pt.eps, pt.t = u_new, sig_new, pt.eps + de_t, pt.t + spec.dt
    servo.check(pores.total(pt.sig, pt.u), loading.target, loading.dq)
    pt.u = pores.settled(pt.u, pt.sig)


def write_csv(result: ElementResult, path) -> None:
    cols = result.columns()
    with open(path, "w", newline="") as fh:
        fh.write(f"# engine={result.engine} servo_error={result.servo_error:.3e} overshoot={result.overshoot:.3e} "
                 f"events={json.dumps(result.events)} spec={json.dumps(result.spec)}\n")
        w = csv.writer(fh)
        w.writerow(list(cols))
        for row in zip(*cols.values()):
            w.writerow([f"{v:.10g}" for v in row])


def write_hdf5(result: ElementResult, path) -> None:
    import h5py
    with h5py.File(path, "w") as h:
        for c, v in result.columns().items():
            h.create_dataset(c, data=v)
        h.create_dataset("stress", data=result.stress)
        h.create_dataset("strain", data=result.strain)
        h.attrs["engine"] = result.engine
        h.attrs["servo_error"] = result.servo_error
        h.attrs["overshoot"] = result.overshoot
        h.attrs["events"] = json.dumps(result.events)
        h.attrs["spec"] = json.dumps(result.spec)


def read_columns(path) -> tuple[dict[str, np.ndarray], dict]:
    """Columns and metadata from a file written by write_csv or write_hdf5."""
    path = str(path)
    if path.endswith((".h5", ".hdf5")):
        import h5py
        with h5py.File(path, "r") as h:
            cols = {k: h[k][()] for k in h.keys() if h[k].ndim == 1}
            meta = {k: h.attrs[k] for k in h.attrs}
        return cols, meta
    with open(path) as fh:
        head = fh.readline()
        rows = list(csv.reader(fh))
    names = rows[0]
    data = np.array(rows[1:], float)
    return {n: data[:, i] for i, n in enumerate(names)}, {"header": head.strip("# \n")}
