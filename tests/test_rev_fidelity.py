"""300-sphere REVs at the paper's void ratios (Dr on e_min 0.6 / e_max 1.0), issue 14: they liquefy
under cyclic loading, they stay at rest under the column's coupling, and a state too loose to
stand is refused with its reason."""
import math

import numpy as np
import pytest

from fvm.lab import element_test as et
from fvm.material import measures as ms
from rev_yade import Pool
from rev_yade.config import RevConfig
from rev_yade.dem.packing import describe, load_or_prepare

pytestmark = pytest.mark.yade

E0_DR59 = float(ms.void_ratio(0.59, 0.6, 1.0))   # 0.764
TOP_ZONE_SIGMA_V = (1950.0 - 1000.0) * 9.81 * 0.5  # the default column's top zone, 4.66 kPa


def test_rev_at_the_papers_void_ratio_liquefies_under_cyclic_loading():
    """Dr 0.59 (e0 0.764), p'0 60 kPa, undrained, CSR 0.3: p' falls below half of p'0 within 8
    cycles (300-sphere REVs on their own void-ratio limits, e0 0.726, cycled elastically: 80 cycles,
    p' -1.5 %, at CSR 0.163). A loading every packing of the measured scatter passes, with margin:
    seeds 1-6 prepared afresh reached p' < 0.5 p'0 in 3.33, 1.87, 0.75, 0.75, 3.25, 0.90 cycles
    (`scripts/probes/rev_seed_scan.py --seeds 1 2 3 4 5 6 --csr 0.3`; e 0.760-0.769). At CSR 0.2,
    the earlier loading, seed 1's packing (e 0.7668) kept p' above 0.879 p'0 for 15 cycles (issue 22):
    there the count is set by the packing's network, not by its void ratio."""
    cfg = RevConfig(n_particles=300, model=1, scale=10.0, seed=1)
    p0 = 60e3
    rate = 3e-3 * math.sqrt(p0 / cfg.density) / cfg.d50    # the largest strain step at I ~ 3e-3
    spec = et.ElementTest(kind="cyclic_triaxial", drainage="isochoric", p0=p0, csr=0.3, target_da=0.05,
                          max_cycles=8, strain_cap=5e-5, dt=5e-5 / rate, zone_data={"void_ratio": E0_DR59})
    with Pool(cfg, backend="inline", n_workers=1) as pool:
        r = et.run(pool, spec, engine="rev_yade")
        packing = describe(pool.packing_info[0]["identity"])
    assert r.p.min() < 0.5 * p0, (r.p.min() / p0, packing)
    assert r.overshoot < 0.05, (r.overshoot, packing)


def held_at_rest(sigma_v: float, seed: int, n: int = 300, e0: float = 0.76) -> np.ndarray:
    """p'/p'0 - 1 of a REV at a column zone's K0 state (K0 0.5, e0 0.76 = Dr 0.6) held 0.5 s at the
    column's macro step with its total stresses constant and undrained (Biot modulus 2 GPa), as the
    zone sits in the column at rest."""
    cfg = RevConfig(n_particles=n, model=1, scale=100.0, seed=seed)
    spec = et.ElementTest(kind="creep", drainage="biot", biot_modulus=2e9, p0=sigma_v * 2 / 3, K0=0.5, dt=4.5e-4,
                          max_steps=1111, strain_cap=1e-6, zone_data={"void_ratio": e0})
    with Pool(cfg, backend="inline", n_workers=1) as pool:
        r = et.run(pool, spec, engine="rev_yade")
    return r.p / r.p[0] - 1


def test_rev_at_the_papers_void_ratio_stays_at_rest_under_the_columns_coupling():
    """The default column's top zone (sigma'_v 4.66 kPa): p' within 2 % (compacted isotropically the
    same REV lost 52-100 % of p', seeds 1-3)."""
    assert np.abs(held_at_rest(TOP_ZONE_SIGMA_V, seed=1)).max() < 0.02


@pytest.mark.slow
def test_a_loose_state_at_the_top_zones_stress_prepares_at_that_stress(tmp_path):
    """e0 0.85 (Dr 0.375) at the top zone's K0 stress prepares and holds at constant volume by one of
    rev_yade.dem.packing.prepare's two paths: compacted at 30 kPa and unloaded, or, where that packing
    flows at rest (PackingFlows: it did on the packings of cache v11, it did not on a cold cache on
    2026-12-18), compacted at its own stress. Under the column's coupling (total stresses held,
    undrained) it still collapses: docs/rev_yade_results.md, 'Loose states'."""
    from rev_yade.dem.packing import P_COMPACT_MIN
    cfg = RevConfig(n_particles=300, model=1, scale=100.0, seed=1, cache_dir=str(tmp_path))
    sv = TOP_ZONE_SIGMA_V
    goal = np.array([-0.5 * sv, -0.5 * sv, -sv])
    rev, loaded = load_or_prepare(cfg, np.diag(goal), 0.85, 1)
    assert not loaded and abs(rev.meta["e"] - 0.85) < 0.01
    at_floor = goal * P_COMPACT_MIN / (-goal.mean())   # the goal's stress ratio at the floor's mean stress
    assert np.allclose(rev.meta["compaction_stress"], goal) or np.allclose(rev.meta["compaction_stress"], at_floor)
    assert rev.meta["settle_error"] < 0.05


@pytest.mark.slow
@pytest.mark.parametrize("depth", [9.5, 5.5, 0.5])
def test_size_study_at_rest_criterion_at_the_default_size(depth):
    """Issue 14's at-rest criterion at the default N (300): zones 1, 5 and 10 of the default column
    (centres 9.5, 5.5, 0.5 m deep), seeds 1-3, |p'/p'0 - 1| < 2 % throughout."""
    sigma_v = (1950.0 - 1000.0) * 9.81 * depth
    drift = [np.abs(held_at_rest(sigma_v, seed)).max() for seed in (1, 2, 3)]
    assert max(drift) < 0.02, drift


@pytest.mark.slow
def test_size_study_critical_state_spread_at_the_default_size():
    """Issue 14's q_cs criterion at the default N (300): drained triaxial at 100 kPa, Dr 0.59 (e0
    0.764), to 40 %; q_cs = mean q over eps_a 20-40 %; seeds 1-3 within +-15 % of their mean."""
    from rev_yade import testing
    q_cs = []
    for seed in (1, 2, 3):
        r = testing.drained_triaxial("periodic", E0_DR59, max_strain=0.40, increment=4e-4, seed=seed)
        q_cs.append(float(np.mean(r.q[r.eps_a > 0.2])))
    q_cs = np.array(q_cs)
    assert np.abs(q_cs / q_cs.mean() - 1).max() < 0.15, q_cs


@pytest.mark.slow   # 7 min of CPU: the search runs through every compaction friction before it gives up
def test_a_state_too_loose_to_stand_is_refused_with_its_reason(tmp_path):
    """Dr 0.25 (e0 0.90) at the top zone's stress: 300-sphere REVs of this contact law cannot hold
    it at rest (they flow at constant volume) or not reach it (the loosest they reach is named); the
    error says which."""
    cfg = RevConfig(n_particles=300, model=1, scale=100.0, seed=1, cache_dir=str(tmp_path))
    sv = TOP_ZONE_SIGMA_V
    with pytest.raises(ValueError, match=r"does not stay at rest.*flows|cannot reach void ratio.*gave e"):
        load_or_prepare(cfg, np.diag([-0.5 * sv, -0.5 * sv, -sv]), 0.90, 1)
