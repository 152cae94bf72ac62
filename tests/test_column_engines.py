"""The seismic column with each engine: geostatic start, mass, P-wave arrival from the engine's moduli.

The DEM case uses the embedded default's REVs (configs/column_default_dem.toml: 300 spheres, model 1
x 100, Dr 0.6 on the paper's void-ratio limits 0.6 / 1.0 (e0 0.76), compacted under K0, one packing
per zone depth, shared through the packing cache with `make run`)."""
import numpy as np
import pytest

from column_cases import DEM_MATERIAL, column_config, equilibrated_column, p_wave_arrival

# 300-sphere REVs never reach the default 1e-5 unbalanced-force ratio (stress granularity ~3e-3)
DEM_EQUILIBRIUM = "[equilibrium]\nratio = 1e-2\nmax_steps = 400"
ENGINES = {"p2psand": ("relative_density = 0.6", ""), "rev_yade": (DEM_MATERIAL, DEM_EQUILIBRIUM)}
Z_AXIS = np.diag([0.0, 0.0, 1.0])  # oedometric probe: eps_zz only


@pytest.mark.parametrize("engine", ["p2psand", pytest.param("rev_yade", marks=pytest.mark.yade)])
def test_geostatic_start_and_mass(engine):
    c = column_config(engine, *ENGINES[engine])
    model = equilibrated_column(c)
    try:
        depth = 10.0 - model.mesh.zone_centroids()[:, 2]
        sigma_v = (1950.0 - 1000.0) * 9.81 * depth  # effective, water table at the surface
        assert np.allclose(-model.effective_stress[:, 2, 2], sigma_v, rtol=0.02)
        assert np.allclose(-model.effective_stress[:, 0, 0], 0.5 * sigma_v, rtol=0.02)
        assert np.allclose(model.pore_pressure(), 1000.0 * 9.81 * depth, rtol=1e-12)
        assert model.mass.sum() == pytest.approx(1950.0 * 10.0, rel=1e-12)
    finally:
        model.material.close()


@pytest.mark.parametrize("engine", ["p2psand", pytest.param("rev_yade", marks=pytest.mark.yade)])
def test_column_at_rest_keeps_its_effective_stress(engine):
    """Saturated, constant lateral total stress, no input motion: 200 macro steps (~0.1 s) after
    equilibrium, every zone keeps p' within 2 % (REVs at the same e0 0.76 but compacted isotropically
    lost 44 % in the top zone by 0.1 s and collapsed from the top down: docs/rev_yade_results.md)."""
    model = equilibrated_column(column_config(engine, *ENGINES[engine]))
    try:
        p0 = -np.trace(model.effective_stress, axis1=1, axis2=2) / 3
        for _ in range(200):
            model.step()
        p = -np.trace(model.effective_stress, axis1=1, axis2=2) / 3
    finally:
        model.material.close()
    assert np.allclose(p, p0, rtol=0.02), p / p0


@pytest.mark.parametrize("biot_modulus", [0.0, 2e9], ids=["dry", "saturated"])
def test_p_wave_arrival_from_p2psand_moduli(biot_modulus):
    c = column_config("p2psand", *ENGINES["p2psand"], zones=40, biot_modulus=biot_modulus, lateral="tied")
    measured, predicted = p_wave_arrival(equilibrated_column(c))
    assert measured == pytest.approx(predicted, rel=0.05)


@pytest.mark.yade
@pytest.mark.parametrize("biot_modulus", [0.0, 2e9], ids=["dry", "saturated"])
def test_p_wave_arrival_from_dem_small_strain_moduli(biot_modulus):
    """Ten REV zones: the pulse lasts 1/1.5 of the transit (P2PSand on this mesh: +1.6 % dry, +2.2 %
    saturated from discretisation). Predicted from each REV's quasi-static oedometric *loading*
    modulus d sigma_zz / d eps_zz in compression (a one-sided probe; the pulse is compressive and
    the REVs are K0-loaded, their unloading modulus is ~25 % higher), not from ``moduli()``, the
    affine upper bound kept for the time step."""
    c = column_config("rev_yade", *ENGINES["rev_yade"], biot_modulus=biot_modulus, lateral="tied")
    model = equilibrated_column(c)
    try:
        constrained = -model.material.probe(-Z_AXIS, one_sided=True)[:, 2, 2]   # d sigma = -M |d eps|
        bulk, shear = model.material.moduli()
        assert np.all(constrained < bulk + 4 * shear / 3)       # the affine bound is an upper bound
        measured, predicted = p_wave_arrival(model, amplitude=2e-3, transits=1.5, constrained_modulus=constrained)
    finally:
        model.material.close()
    assert measured == pytest.approx(predicted, rel=0.05)
