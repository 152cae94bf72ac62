"""Packing preparation (cloud -> compaction at a tuned friction -> consolidation) and its disk cache.

The REV is servo-driven (strain rate proportional to the stress error, `Rev.servo`): compaction
with a compaction friction mu_c (rolling friction scaled alike, mu_r,c = mu_r mu_c / mu) to the
goal's stress ratio at max(p_goal, compaction_floor) (``compaction = "k0"``, the default: the packing
forms under its zone's K0 deviator, as a deposit does) or to its mean stress by isotropic straining
(``"isotropic"``), then mu and mu_r restored on all contacts, then consolidation to the full goal
stress (each component within stress_tol/4 of |p_goal|, unbalanced force ratio < 0.01), then
settling (`settle`: hold and re-servo until the stress stays within stress_tol/2; a packing that
keeps flowing at constant volume raises `PackingFlows`). The final void ratio decreases with mu_c,
which is tuned by secant/bisection until |e - e0| <= e_tol. Why the K0 recipe: isotropically
compacted 300-sphere REVs at the paper's e0 0.76 held their K0 state at constant volume but
collapsed in the column at rest, top zone first (docs/rev_yade_results.md, issue 14).
"""
from __future__ import annotations

import gzip
import json
import os
import socket
import time
from pathlib import Path

import numpy as np

from ..config import COMPACTION_FLOOR, RevConfig
from .scene import Rev

# (mu_c, e) first guess only: 0 and 0.6 from yade-notes (N 1000, 100 kPa); 0.167-0.354 measured with
# this servo (N 300, Toyoura x 100, compaction at 30 and 88 kPa)
_PRIOR = np.array([[0.0, 0.552], [0.167, 0.697], [0.28, 0.758], [0.354, 0.805], [0.6, 0.984]])
PRIOR_SLOPE = float((_PRIOR[3, 1] - _PRIOR[1, 1]) / (_PRIOR[3, 0] - _PRIOR[1, 0]))  # de/dmu_c ~ 0.58
MU_C_MAX = 1.0
P_COMPACT_MIN = COMPACTION_FLOOR   # Pa: the default lowest compaction mean stress (see prepare)
MAX_SERVO_FAILURES = 3  # servo runs out of budget -> RuntimeError
SETTLE_ROUNDS = 4       # hold / re-servo rounds after consolidation
FLOW_AT_REST = 0.05     # stress change / p' in a quiet spell beyond which a packing flows at rest


class PackingFlows(ValueError):
    """The packing cannot be held at rest at its goal: it flows at constant volume."""


def prep_budget(cfg: RevConfig) -> int:
    """DEM steps allowed per servo stage: cfg.prep_max_steps, else 60000 (N/300)^(1/3) (the strain
    to apply is fixed; the relaxation time grows with the cell size ~ N^(1/3))."""
    if cfg.prep_max_steps:
        return int(cfg.prep_max_steps)
    return int(60000 * (cfg.n_particles / 300) ** (1 / 3))


def settle_steps(cfg: RevConfig) -> int:
    """Quiet DEM steps per settling round: 3000 (N/300)^(1/3), tens of wave transits of the REV."""
    return int(3000 * (cfg.n_particles / 300) ** (1 / 3))


def settle(rev: Rev, goal: np.ndarray, cfg: RevConfig, log=None) -> tuple[int, float]:
    """Age the consolidated REV: hold it at zero strain rate and re-servo, until its stress stays
    within stress_tol/2 of |p_goal| on every component through a quiet spell (the servo stops on a
    state that still moves, and a loose low-stress packing then relaxes by a few %). If
    SETTLE_ROUNDS do not suffice (a fragile packing keeps creeping), the last re-servo's state is
    kept: at the goal, with a residual drift of about the last quiet error (logged).
    -> (rounds, max error / |p_goal| after the last quiet spell)."""
    p = abs(np.trace(goal)) / 3
    mask = np.ones((3, 3)) if rev.periodic else np.eye(3)
    for k in range(1, SETTLE_ROUNDS + 1):
        rev.set_velocity_gradient(np.zeros((3, 3)))
        rev.run_steps(settle_steps(cfg))
        err = float(np.abs((rev.servo_stress() - goal) * mask).max()) / p
        if log:
            log(f"  settling round {k}: stress error {err:.2%} of p after {settle_steps(cfg)} quiet steps")
        if err <= cfg.stress_tol / 2:
            return k, err
        rev.servo(goal, cfg.stress_tol / 4, prep_budget(cfg), what="settling")
    if log:
        log(f"  settling: still drifting {err:.2%} per quiet spell after {SETTLE_ROUNDS} rounds; kept at the goal")
    return SETTLE_ROUNDS, err


def _void_ratio(rev: Rev) -> float:
    _, vol, _ = rev.centre_volume()
    return vol / rev.solid_volume - 1.0


def check_goal(cfg: RevConfig, stress: np.ndarray) -> np.ndarray:
    stress = np.asarray(stress, float)
    if stress.shape != (3, 3) or not np.allclose(stress, stress.T):
        raise ValueError(f"packing: stress must be a symmetric 3x3 tensor, got {stress}")
    if np.linalg.eigvalsh(stress).max() >= 0:
        raise ValueError(f"packing: stress must be compressive (all principal values < 0 Pa), got {np.diag(stress)}")
    if cfg.boundary == "walls" and np.abs(stress - np.diag(np.diag(stress))).max() > 0:
        raise ValueError(f"packing: wall REVs need a diagonal initial stress, got {stress}")
    return stress


def compact(rev: Rev, cfg: RevConfig, mu_c: float, target: np.ndarray, ptol: float, budget: int) -> float:
    """Compact ``rev`` with compaction friction mu_c (rolling friction scaled alike) to ``target``
    [3,3]: its mean stress by isotropic straining (cfg.compaction 'isotropic', or an isotropic
    target), or the whole tensor ('k0': the packing forms under the goal's stress ratio, as a
    deposit does); then restore mu and mu_r. -> void ratio."""
    rolling = {"scaled": cfg.mu_r * mu_c / cfg.mu if cfg.mu > 0 else 0.0, "zero": 0.0, "full": cfg.mu_r}
    named = cfg.compaction_rolling in rolling
    rev.set_friction(mu_c, rolling[cfg.compaction_rolling] if named else float(cfg.compaction_rolling))
    isotropic = cfg.compaction == "isotropic" or np.allclose(target, np.trace(target) / 3 * np.eye(3))
    rev.servo(target, ptol, budget, mean_only=isotropic, boost_max=1e4,
              what=f"compaction (mu_c {mu_c:.3f}, {cfg.compaction})")
    rev.set_friction(cfg.mu, cfg.mu_r)
    return _void_ratio(rev)


def preshear(rev: Rev, cfg: RevConfig, goal: np.ndarray, ptol: float, budget: int) -> None:
    """``cfg.preshear`` drained unload-reload cycles of the consolidated REV: to the isotropic stress
    of the goal's mean and back to the goal (stress-driven, at the preparation's servo rates). A
    network compacted under its K0 deviator has met only that loading; its first unloading in a
    column (a P-wave's extension half) rearranges it. The cycles let it meet that path drained,
    as a deposit does under the small stress changes of its history."""
    p = -np.trace(goal) / 3
    for k in range(cfg.preshear):
        rev.servo(-p * np.eye(3), ptol, budget, what=f"pre-shear {k + 1}: unloading to isotropic")
        rev.servo(goal, ptol, budget, what=f"pre-shear {k + 1}: reloading")


def void_ratio_limits(cfg: RevConfig, p: float, seeds=(1, 2, 3)) -> dict:
    """The REVs' own void-ratio range at mean stress p (Pa, compression-positive): e_min from
    frictionless compaction (mu_c = 0), e_max from compaction at the highest friction the
    preparation uses (mu_c = MU_C_MAX); one fresh cloud per seed. A frictionless packing seldom
    meets the servo's unbalanced-force criterion: its e is kept when the stress is within stress_tol.
    -> {'e_min': [...], 'e_max': [...], 'stress_error': [...]}"""
    iso = -p * np.eye(3)
    out = {"e_min": [], "e_max": [], "stress_error": []}
    for seed in seeds:
        for key, mu_c in (("e_min", 0.0), ("e_max", MU_C_MAX)):
            rev = Rev.cloud(cfg, seed)
            try:
                compact(rev, cfg, mu_c, iso, cfg.stress_tol / 4, prep_budget(cfg))
            except RuntimeError:
                pass
            err = float(np.abs(np.trace(rev.servo_stress()) / 3 + p) / p)
            if err > cfg.stress_tol:
                raise RuntimeError(f"void_ratio_limits: compaction at mu_c {mu_c} ended {err:.1%} off p = {p} Pa")
            out[key].append(_void_ratio(rev))
            out["stress_error"].append(err)
    return out


def prepare(cfg: RevConfig, stress: np.ndarray, e0: float, seed: int, log=None) -> Rev:
    """Build a REV at void ratio e0 (+-e_tol) and stress [3,3] (tension-positive, Pa).

    Compaction at max(p_goal, cfg.compaction_floor) (default 30 kPa, COMPACTION_FLOOR): below a few
    tens of kPa a quasi-static compaction needs ~1/sqrt(p) more steps (rate cap I <= PREP_INERTIAL)
    and its e(mu_c) is noisier; the packing is then unloaded to the goal by the consolidation servo
    (e changes by ~1e-4 with these stiff contacts). A loose packing unloaded so may not hold at rest
    (`PackingFlows`: at 3 kPa e0 0.85 flowed, 18 % of p' in a quiet spell); it is then compacted at
    the goal stress itself, as the top of a deposit is. A packing compacted at its own stress below
    COMPACTION_FLOOR (that fallback, or a lower cfg.compaction_floor) gets mu_c at most mu (above
    it e falls: restoring mu lets the contacts slide; 3 kPa, e 0.883 at mu_c 0.61, 0.852-0.869 at
    0.81-1.0)."""
    goal = check_goal(cfg, stress)
    p = -np.trace(goal) / 3
    t0 = time.time()
    p_c = max(p, cfg.compaction_floor)

    def at_goal():   # compaction at the goal's own stress below COMPACTION_FLOOR: mu_c at most mu
        target = goal if cfg.compaction == "k0" else np.eye(3) * -p
        return _prepare(cfg, goal, e0, seed, target, _budget(cfg, p), min(cfg.mu, MU_C_MAX), t0, log)

    if p_c == p and p < COMPACTION_FLOOR:
        return at_goal()
    try:
        return _prepare(cfg, goal, e0, seed, _compaction_goal(cfg, goal, p_c), _budget(cfg, p_c), MU_C_MAX, t0, log)
    except PackingFlows as unloaded:
        if p_c == p:
            raise
        if log:
            log(f"  {unloaded}\n  -> compacting at the goal stress instead of {p_c / 1e3:g} kPa")
        try:
            return at_goal()
        except (ValueError, RuntimeError) as exc:
            raise type(exc)(f"{exc}. Compacted at {p_c / 1e3:g} kPa and unloaded instead: {unloaded}") from None


def _compaction_goal(cfg: RevConfig, goal: np.ndarray, p_c: float) -> np.ndarray:
    """The compaction target [3,3] at mean stress p_c (Pa, compression +): the goal's stress ratio
    ('k0') or isotropic."""
    iso = np.eye(3) * -p_c
    return goal * (np.trace(iso) / np.trace(goal)) if cfg.compaction == "k0" else iso


def _budget(cfg: RevConfig, p_c: float) -> int:
    """DEM steps per servo stage of a preparation compacted at mean stress p_c (Pa, compression +):
    prep_budget, times COMPACTION_FLOOR / p_c below COMPACTION_FLOOR. Measured: at 3.1 kPa (the
    default column's top zone, e0 0.76, N 300) 3.1 x failed 3 of 6 trials (unbalanced force
    0.013-0.025 against 0.01); 9.3 x converged in 3 of 3 (docs/column_vs_paper.md, section 6)."""
    return prep_budget(cfg) if p_c >= COMPACTION_FLOOR else int(prep_budget(cfg) * COMPACTION_FLOOR / p_c)


def _prepare(cfg: RevConfig, goal: np.ndarray, e0: float, seed: int, iso: np.ndarray, budget: int,
             mu_c_max: float, t0: float, log) -> Rev:
    """The search of ``prepare`` with compaction to ``iso`` [3,3] and mu_c in [0, mu_c_max], then
    settling; -> the REV, or ValueError / PackingFlows / RuntimeError."""
    rev = None
    tried: list[tuple[float, float]] = []
    ptol = cfg.stress_tol / 4
    failures: list[str] = []

    def trial(mu_c):
        """-> (e, servo reached its goal?); a trial whose servo runs out of budget counts as a miss
        (its e steers the search) and is never accepted."""
        rev.load_bytes(cloud_bytes, sort=False)   # the order as before issue 24: the same packing per key
        ok = True
        try:
            compact(rev, cfg, mu_c, iso, ptol, budget)
            rev.servo(goal, ptol, budget, what=f"consolidation (mu_c {mu_c:.3f})")
            preshear(rev, cfg, goal, ptol, budget)
        except RuntimeError as exc:
            ok = False
            failures.append(str(exc))
            if log:
                log(f"  {exc}")
            if len(failures) >= MAX_SERVO_FAILURES:   # fail fast: the goal is out of reach
                raise RuntimeError(f"packing: {len(failures)} servo runs failed (tried mu_c, e: "
                                   f"{tried + [(mu_c, _void_ratio(rev))]}); last: {exc}") from None
        e = _void_ratio(rev)
        tried.append((mu_c, e))
        tried_v.append((mu_c, e))
        if log:
            log(f"  mu_c={mu_c:.4f} -> e={e:.4f} ({time.time() - t0:.1f} s)")
        return e, ok

    def next_mu():
        lo = [t for t in tried_v if t[1] < e0]   # too dense: mu_c too low
        hi = [t for t in tried_v if t[1] > e0]
        if lo and hi:
            a, b = max(lo, key=lambda t: t[0]), min(hi, key=lambda t: t[0])
            if b[0] <= a[0]:          # noise: e(mu_c) not monotonic here; split the overlap
                return 0.5 * (a[0] + b[0])
            mu = a[0] + (e0 - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            return min(max(mu, a[0] + 0.1 * (b[0] - a[0])), b[0] - 0.1 * (b[0] - a[0]))
        # one side only: a step of 1.3 x the miss along the prior's mean slope de/dmu_c (to bracket)
        if lo:
            m, e = max(lo, key=lambda t: t[0])
            return None if m >= mu_c_max else min(mu_c_max, m + max(0.02, 1.3 * (e0 - e) / PRIOR_SLOPE))
        m, e = min(hi, key=lambda t: t[0])
        return None if m <= 0.0 else max(0.0, m - max(0.02, 1.3 * (e - e0) / PRIOR_SLOPE))

    # e(mu_c) is noisy for small N (scatter ~0.01 at N = 300, even bimodal): after 6 misses,
    # restart the search from another cloud (seed + 7919 k), from the best mu_c so far
    mu = min(float(np.interp(e0, _PRIOR[:, 1], _PRIOR[:, 0])), mu_c_max)
    best = None
    for variant in range(4):
        cloud_seed = int(seed) + 7919 * variant
        rev = Rev.cloud(cfg, cloud_seed)
        cloud_bytes = rev.to_bytes()
        tried_v: list[tuple[float, float]] = []
        if best is not None:
            mu = best[0]
        for _ in range(6):
            e, ok = trial(mu)
            if ok and (best is None or abs(e - e0) < abs(best[1] - e0)):
                best = (mu, e, rev.to_bytes(), cloud_seed)
            if ok and abs(e - e0) <= cfg.e_tol:
                break
            mu = next_mu()
            if mu is None:
                break
        if best is not None and abs(best[1] - e0) <= cfg.e_tol:
            break
    if best is None:
        raise RuntimeError(f"packing: no servo run reached the goal stress {np.round(np.diag(goal))} Pa "
                           f"(tried mu_c, e: {tried}); last: {failures[-1]}")
    mu_c, e_c, data, cloud_seed = best
    if abs(e_c - e0) > cfg.e_tol:
        es = [e for _, e in tried]
        raise ValueError(f"packing: cannot reach void ratio e0 = {e0} at stress {np.round(np.diag(goal))} Pa: "
                         f"compaction frictions {min(m for m, _ in tried):.3f}-{max(m for m, _ in tried):.3f} "
                         f"(at most {mu_c_max:g}) gave e {min(es):.4f}-{max(es):.4f} (tried mu_c, e: {tried})")
    rev.load_bytes(data, sort=False)
    rounds, settle_error = settle(rev, goal, cfg, log)
    if settle_error > FLOW_AT_REST:
        raise PackingFlows(f"packing: at e0 = {e0} and stress {np.round(np.diag(goal))} Pa the REV does not stay at "
                           f"rest: held at constant volume after {rounds} re-servos, its stress still moved "
                           f"{settle_error:.0%} of p' within {settle_steps(cfg)} DEM steps (a contact network too loose "
                           f"to carry this stress ratio flows, as in static liquefaction; e reached "
                           f"{_void_ratio(rev):.4f}). Denser states hold: see docs/rev_yade_results.md, 'Loose states'")
    e_settled = _void_ratio(rev)
    if log and abs(e_settled - e0) > cfg.e_tol:   # a fragile packing that collapsed while settling
        log(f"  warning: e {e_settled:.4f} after settling, {e_settled - e0:+.4f} off e0 = {e0} (e_tol {cfg.e_tol})")
    rev.newton.damping = cfg.damping
    rev.meta.update(e0=float(e0), seed=int(seed), mu_c=mu_c, e=e_settled, compaction_stress=np.diag(iso).tolist(),
                    goal=goal.tolist(), settle_rounds=rounds, settle_error=settle_error,
                    stress=rev.servo_stress().tolist(), cloud_seed=cloud_seed, prep_seconds=time.time() - t0, trials=tried)
    return rev


def identity(rev: Rev, key: str) -> dict:
    """What names a packing beyond its seed (a seed does not pin a packing across code versions):
    its cache ``key``, void ratio ``e``, the stress reached (Pa, tension-positive diagonal), the
    geometric coordination 2 C / N (all spheres) and the mechanical one (rattlers removed, with
    the rattler fraction), and the compaction friction mu_c that made it."""
    from .structure import contact_structure
    s = contact_structure(rev)
    geometric = rev.measure()["coordination"]
    stress = np.asarray(rev.meta.get("stress", rev.servo_stress()), float)
    return dict(key=key, e=float(rev.meta["e"]), stress=np.diag(stress).tolist(),
                coordination=float(geometric), mechanical_coordination=float(s["coordination"]),
                rattler_fraction=float(s["rattler_fraction"]), mu_c=float(rev.meta["mu_c"]),
                prepared_by=rev.meta.get("prepared_by", "unknown"))


def source_commit() -> str:
    """The git commit of this source tree (``+dirty`` with uncommitted changes), or 'unknown'."""
    import subprocess
    here = Path(__file__).resolve().parents[1]   # rev_yade
    try:
        run = lambda *a: subprocess.run(["git", "-C", str(here), *a], capture_output=True, text=True,  # noqa: E731
                                        timeout=10, check=True).stdout.strip()
        return run("rev-parse", "--short=12", "HEAD") + ("+dirty" if run("status", "--porcelain", "--", ".") else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def describe(ident: dict) -> str:
    """One line naming a packing (for logs, study tables, assertion messages)."""
    return (f"packing {ident['key']} (e {ident['e']:.4f}, coordination {ident['coordination']:.2f} geometric / "
            f"{ident['mechanical_coordination']:.2f} mechanical, mu_c {ident['mu_c']:.4f})")


def load_or_prepare(cfg: RevConfig, stress: np.ndarray, e0: float, seed: int, log=None) -> tuple[Rev, bool]:
    """The cached packing for (cfg, stress, e0, seed) or a new one (then written). -> (rev, loaded);
    ``rev.meta['identity']`` names the packing (:func:`identity`)."""
    goal = check_goal(cfg, stress)
    key = cfg.packing_key(goal, e0, seed)
    d = cfg.cache_path()
    found = find(cfg, key)
    if found is not None:
        data, where = found
        if where == "library":   # seeds the cache, so later loads (other ranks, jobs) read it there
            publish(d, key, data, (cfg.library_path() / f"{key}.json").read_text())
            if log:
                log(f"  shipped packing {key} (data/packings) copied into the cache")
        rev = Rev.from_bytes(cfg, data, damping=cfg.damping)
        rev.meta["identity"] = identity(rev, key)
        return rev, True
    rev = prepare(cfg, goal, e0, seed, log)
    rev.meta["prepared_by"] = source_commit()
    data = rev.to_bytes()
    cached = publish(d, key, data, json.dumps(dict(config=cfg.to_dict(), meta=rev.meta), indent=1))
    if cached != data and log:
        log("  another process cached this packing first: continuing from its bytes")
    # continue from the bytes cached, as a later load will: a live scene and its reload differ
    # by round-off, which chaos amplifies (a cold-cache run would not repeat a warm-cache one)
    rev.load_bytes(cached, damping=cfg.damping)
    rev.meta["identity"] = identity(rev, key)
    return rev, False


def find(cfg: RevConfig, key: str) -> tuple[bytes, str] | None:
    """The packing ``key``'s scene bytes and where they were found: the cache ('cache') or the
    packings shipped with the code ('library', `RevConfig.library_path`); None if neither has it."""
    f = cfg.cache_path() / f"{key}.scene"
    if f.exists():
        return f.read_bytes(), "cache"
    shipped = cfg.library_path() / f"{key}.scene.gz"
    if shipped.exists():
        return gzip.decompress(shipped.read_bytes()), "library"
    return None


def publish(d: Path, key: str, data: bytes, meta: str) -> bytes:
    """Write ``<key>.scene`` (and its ``.json``) into the cache ``d`` unless another process (a
    rank, a job; this host or another on a shared file system) has written it first; return the
    cached bytes, the first writer's. Race-free: a unique temporary file, hard-linked into place
    (create-if-absent), renamed where the file system has no hard links."""
    d.mkdir(parents=True, exist_ok=True)
    f = d / f"{key}.scene"
    tmp = d / f".{key}.{socket.gethostname()}.{os.getpid()}.tmp"
    tmp.write_bytes(data)
    try:
        os.link(tmp, f)
    except FileExistsError:
        return f.read_bytes()
    except OSError:        # no hard links here
        os.replace(tmp, f)
    finally:
        tmp.unlink(missing_ok=True)
    tmp.write_text(meta)
    os.replace(tmp, d / f"{key}.json")
    return data
