"""One element-test driver for every ``Material`` (one material point, mixed stress/strain control).

A test is data (:class:`ElementTest`); :func:`control` turns it into a linear control law
(strain-driven triaxial: sigma_xx and sigma_yy each held; stress-driven cyclic triaxial with a Biot
modulus: axisymmetric, eps_xx = eps_yy and the mean lateral total stress held, since the secant servo
over-corrects the elastic xx-yy mode otherwise)
  strain increment  d_eps = b * drive + A x,   rows  C sigma_total(after the step) = target,
with x the unknown strain components solved each step by a *predictor*: a tangent (the engine's
elastic ``moduli()`` in strain-driven tests, an isotropic secant learnt from the observed response
in stress-driven ones) plus the part of the last step's response that tangent did not explain
(for independently held lateral stresses only its mean part, see ``run``), forgotten at every load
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
KINDS = ("triaxial", "cyclic_triaxial", "simple_shear", "hold", "creep")
DRAINAGE = ("drained", "isochoric", "biot")
OVERSHOOT = 0.04   # cyclic: largest q beyond +-amp a step may reach, as a fraction of amp
GAIN_MIN = 1.0 / 64   # cyclic: least servo gain (halved on each sign-alternating error, see run)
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
    lag_servo: bool = False            # cyclic: fit and invert a lagged shear response (see run)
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
        # sigma_xx, sigma_yy each held; only their mean's unexplained response is fed forward (see run)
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


def run(material, spec: ElementTest, engine: str = "", progress=None) -> ElementResult:
    """Run ``spec`` on a Material (only the protocol is used). Returns an ElementResult.
    ``progress(done, extra)``, if given, is called after every step of a cyclic test with the
    cycles done and a text giving p'/p'0 (e.g. `fvm.app.progress.Progress` over ``max_cycles``)."""
    sig0 = spec.initial_stress()
    material.initialize(sig0.copy(), **spec.zone_data)
    ctl = control(spec)
    k = ctl.A.shape[1]
    sig = sig0[0].copy()                  # effective, tension positive
    eps = np.zeros((3, 3))
    u = 0.0                               # excess pore pressure (compression positive)
    held = ctl.C @ to_voigt(sig)          # held total stress rows (initial values)
    target = held.copy()
    one = np.array([1, 1, 1, 0, 0, 0.])
    a2M = spec.biot_alpha ** 2 * spec.biot_modulus if spec.drainage == "biot" else 0.0
    p0 = spec.p0

    def total(s, uu):  # Voigt total stress, tension positive
        v = to_voigt(s)
        return v - spec.biot_alpha * uu * one if spec.drainage == "biot" else v

    def reduced_elastic(b):
        K, G = (float(v[0]) for v in material.moduli())
        Tt = elastic_tangent(K, G) + a2M * np.outer(one, one)
        return ctl.C @ Tt @ ctl.A, ctl.C @ Tt @ b

    cyc = spec.kind == "cyclic_triaxial"
    qrow = QROW
    q_static = float(ms.triaxial_deviator(sig0)[0])
    amp = 2.0 * spec.csr * p0
    dq = spec.stress_increment * p0
    qdir, q_t, phase = 1.0, q_static, 0.0
    hc_ext = [0.0, 0.0, 0.0, 0.0]         # (cur max, cur min, prev max, prev min) of eps_a
    rec = {c: [] for c in COLUMNS}
    rec_s, rec_e = [], []
    events: dict = {}
    servo_err = overshoot = K_max = G_max = 0.0
    gain, err_prev = 1.0, 0.0             # cyclic: servo gain, last step's q error (Pa)
    lag = cyc and spec.lag_servo
    dev_prev = np.zeros((3, 3))           # lag servo: the last step's deviatoric strain increment
    lag_sums = np.zeros(5)                # lag servo: weighted e.e, e.e', e'.e', s.e, s.e'
    G_lag = 0.0                           # lag servo: the lagged shear modulus (Pa), <= 0 relaxes
    t = 0.0

    def record():
        e_a = float(ms.axial_strain(eps))
        rec["time"].append(t)
        rec["eps_a"].append(e_a)
        rec["eps_v"].append(float(ms.volumetric_strain(eps)))
        rec["gamma"].append(float(ms.shear_strain(eps)))
        rec["q"].append(float(ms.triaxial_deviator(sig)))
        rec["p"].append(float(ms.mean_stress(sig)))
        rec["tau"].append(float(sig[0, 2]))
        rec["pore_pressure"].append(u)
        rec["cycle"].append(phase)
        rec_s.append(sig.copy())
        rec_e.append(eps.copy())

    record()
    for it in range(1, spec.max_steps + 1):
        reset = False
        if cyc:  # advance the q target, reversing at +-amp
            q_new = q_t + qdir * dq
            lim = q_static + qdir * amp
            if qdir * (q_new - lim) >= 0.0:
                q_new = lim
            q_now = float(ms.triaxial_deviator(sig))
            if q_t == lim and abs(q_now - lim) <= 0.02 * amp:
                qdir = -qdir
                reset = True
                hc_ext[2:] = hc_ext[:2]
                # the new target starts from q as it is: from the limit it would first drive q on
                # towards the old limit (reversal happens within 2 % of it), with the stiff secant of
                # a reset, and q overshot there (issue 14)
                q_new = q_now + qdir * dq
            phase += abs(q_new - q_t) / (4.0 * amp)
            q_t = q_new
            target = held.copy()
            target[-1] = q_t   # row [0.5, 0.5, -1] of the tension-positive total stress is q
        b = ctl.b * ctl.drive
        x = np.zeros(k)
        if k:
            y_now = ctl.C @ total(sig, u)
            J_el, c_el = reduced_elastic(b)
            if reset or it == 1:
                sec_num = sec_den = 0.0
                unfed_gain, unfed_fit = 1.0, np.zeros(2)
                lag_sums[:] = 0.0
                G_lag = 0.0
                unexplained = np.zeros(k)
                Ks, Gs = (float(v[0]) for v in material.moduli())
            if ctl.drive != 0.0:   # strain-driven: elastic tangent
                J, c = J_el, c_el
            else:                  # stress-driven: isotropic secant tangent (Ks, Gs) learnt below
                J = ctl.C @ (elastic_tangent(Ks, Gs) + a2M * np.outer(one, one)) @ ctl.A
                c = np.zeros(k)
            # the last step's unexplained response is fed forward, projected by ctl.feed: for two
            # independently held lateral stresses only its mean. Their difference is a mode that the
            # yield surface relaxes by itself; fed back into itself it grew step by step from
            # round-off, with a factor -1.11 at a relaxation of 0.58 per step, and the result
            # depended on the CPU's BLAS kernel (issue 12); left to the proportional correction it
            # decays by the relaxation factor.
            feed = unexplained if ctl.feed is None else ctl.feed @ unexplained
            pending = spec.feedforward * feed
            if lag:   # the response still to come from the last step replaces the fed-forward part
                pending = ctl.C @ to_voigt(2.0 * G_lag * dev_prev)
            wanted = target - y_now - c - pending
            if ctl.feed is not None:   # the unfed mode's correction, scaled up by its learnt gain
                wanted = ctl.feed @ wanted + unfed_gain * (wanted - ctl.feed @ wanted)
            x = np.linalg.solve(J, wanted)
        x *= gain
        de = b + ctl.A @ x
        nrm = np.linalg.norm(de)
        scale = min(1.0, spec.strain_cap / nrm) if nrm > 0 else 1.0
        if cyc:   # no step may carry q past its limit by more than OVERSHOOT amp, even if elastic
            # with the stiffest moduli seen so far: a liquefied DEM REV reports the moduli of its
            # few contacts, and its network re-forms within a step as it dilates
            K_el, G_el = (float(v[0]) for v in material.moduli())
            K_max, G_max = max(K_max, K_el), max(G_max, G_el)
            dq_elastic = float(qrow @ elastic_tangent(K_max, G_max) @ de) * scale
            side = 1.0 if dq_elastic > 0 else -1.0     # towards either limit
            room = side * (q_static + side * amp - float(ms.triaxial_deviator(sig))) + OVERSHOOT * amp
            if side * dq_elastic > room > 0:
                scale *= room / (side * dq_elastic)
        de *= scale
        x *= scale
        de_t = from_voigt(de)
        sig_new = material.step((de_t / spec.dt)[None], spec.dt)[0]
        u_new = u - spec.biot_modulus * spec.biot_alpha * float(np.trace(de_t)) if spec.drainage == "biot" else u
        if k:
            dy = ctl.C @ total(sig_new, u_new) - y_now
            unexplained = dy - J @ x - scale * c
            if ctl.feed is not None:
                unfed_gain, unfed_fit = learn_unfed_gain(ctl.feed, J @ x, dy - scale * c, unfed_fit, p0)
            if ctl.drive == 0.0:  # observed secant moduli, bounded by the elastic ones
                K_el, G_el = (float(v[0]) for v in material.moduli())
                ds_t = sig_new - sig
                dev_e = de_t - np.trace(de_t) / 3.0 * np.eye(3)
                ee = float(np.sum(dev_e * dev_e))
                if ee > 0:
                    # cyclic: least squares over the recent steps, not the last one alone (memory 0): a
                    # wall REV's stress lags its strain (about half of a step's response relaxes in the
                    # next), so a small step after a larger one saw a secant near zero or negative, and
                    # the next step jumped by the strain cap
                    memory = SECANT_MEMORY if cyc else 0.0
                    dev_s = ds_t - np.trace(ds_t) / 3.0 * np.eye(3)
                    sec_num = memory * sec_num + float(np.sum(dev_s * dev_e))
                    sec_den = memory * sec_den + ee
                    Gs = min(max(sec_num / (2 * sec_den), 1e-6 * G_el), 2.0 * G_el)
                    if lag:
                        # ds = 2 G0 de + 2 G1 de_prev by weighted least squares (ridge on G1, which is
                        # unidentifiable when the increments repeat: only G0 + G1 is seen then)
                        lag_sums[:] = memory * lag_sums + [ee, float(np.sum(dev_e * dev_prev)),
                                                           float(np.sum(dev_prev * dev_prev)),
                                                           float(np.sum(dev_s * dev_e)), float(np.sum(dev_s * dev_prev))]
                        a11, a12, a22, b1, b2 = lag_sums
                        ridge = LAG_RIDGE * a11
                        det = a11 * (a22 + ridge) - a12 * a12
                        if det > LAG_MIN_CONDITION * a11 * (a22 + ridge):   # else the plain secant
                            g0 = (b1 * (a22 + ridge) - a12 * b2) / det
                            g1 = (a11 * b2 - a12 * b1) / det
                            # the immediate modulus is at least the relaxed (plain) secant: G1 <= 0
                            Gs = min(max(0.5 * g0, Gs), 2.0 * G_el)
                            G_lag = min(max(0.5 * g1, -Gs), 0.0)
                        else:
                            G_lag = 0.0
                    dev_prev = dev_e
                dv = float(np.trace(de_t))
                if abs(dv) > 1e-14 and a2M == 0.0:  # with a Biot modulus dv is tiny and noisy
                    Ks = min(max(float(np.trace(ds_t)) / 3.0 / dv, 1e-6 * K_el), 2.0 * K_el)
        u = u_new
        sig = sig_new
        eps = eps + de_t
        t += spec.dt
        sv = to_voigt(sig)
        if spec.drainage == "biot":
            sv = sv - spec.biot_alpha * u * one
        if k:
            err = float(np.abs(ctl.C @ sv - target).max()) / p0
            servo_err = max(servo_err, err)
        if cyc and not lag:   # a q error that changes sign from step to step and exceeds the target's
            # own step is the servo ringing: a response that lags its strain (a wall REV's stress relaxes
            # by about half in the next step) taught it a secant near zero; halve the gain, recover it
            # once quiet (the lag servo models the lag instead, at gain 1)
            e_q = float(ctl.C[-1] @ sv - target[-1])
            ringing = e_q * err_prev < 0 and min(abs(e_q), abs(err_prev)) > dq
            gain = max(0.5 * gain, GAIN_MIN) if ringing else min(1.0, 1.25 * gain)
            err_prev = e_q
        if spec.drainage == "isochoric":  # excess pore pressure holding the lateral/vertical total stress
            ax = 2 if spec.kind == "simple_shear" else 0
            u = float(sig[ax, ax] - sig0[0, ax, ax])
        e_a = float(ms.axial_strain(eps))
        hc_ext[0] = max(hc_ext[0], e_a)
        hc_ext[1] = min(hc_ext[1], e_a)
        if it % spec.record_every == 0:
            record()
        pn = float(ms.mean_stress(sig))
        if cyc:
            overshoot = max(overshoot, (abs(float(ms.triaxial_deviator(sig)) - q_static) - amp) / amp)
            if "N_liquefaction" not in events and pn < 0.05 * p0:
                events["N_liquefaction"] = phase
            da = max(hc_ext[0], hc_ext[2]) - min(hc_ext[1], hc_ext[3])
            for lvl in (0.01, 0.02, 0.05, 0.09):
                key = f"N_DA_{lvl:g}"
                if key not in events and da >= lvl:
                    events[key] = phase
            if "N_SA_0.09" not in events and abs(e_a) >= 0.09:
                events["N_SA_0.09"] = phase
            if progress is not None:
                progress(phase, f"p'/p'0 {pn / p0:.3f}, double amplitude {da:.2%}")
            if da >= spec.target_da or phase >= spec.max_cycles:
                break
        elif spec.kind not in ("hold", "creep"):
            strain = abs(e_a) if spec.kind == "triaxial" else abs(float(ms.shear_strain(eps)))
            if strain >= spec.max_strain - 1e-12:
                break
    if it % spec.record_every:
        record()
    arr = {c: np.asarray(v, float) for c, v in rec.items()}
    sd = asdict(spec)
    sd["zone_data"] = {kk: np.asarray(vv).tolist() for kk, vv in spec.zone_data.items()}
    return ElementResult(**arr, stress=np.array(rec_s), strain=np.array(rec_e), spec=sd,
                         engine=engine or type(material).__name__, servo_error=servo_err, overshoot=overshoot,
                         events=events)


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
