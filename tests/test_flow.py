"""Darcy flow between zones (fvm.core.flow) against closed-form answers: Terzaghi's consolidation
series, the drained limit, steady seepage, mass conservation, hydrostatic rest; k = 0 is the
undrained run bit for bit; config errors name key, value and range."""
import tomllib

import numpy as np
import pytest

from conftest import REPO
from fvm.spec import config
from fvm.core.boundary import Pressure
from fvm.core.flow import GAMMA_G, Drained, Flow, Inflow
from fvm.core.mesh import box, column
from fvm.core.model import Model
from fvm.lab.consolidation import consolidate, oedometer, settle
from fvm.material import LinearElastic
from fvm.material.schema import ConfigError
from fvm.site.column import attach_base_motion, build_model, prepare_motion

E, NU, M, RHO, LOAD = 50e6, 0.3, 1e8, 2000.0, 100e3   # Pa, -, Pa, kg/m3, Pa (compression)


def terzaghi_degree(time_factor, terms=400):
    """Degree of consolidation U(T_v) of a layer drained at one face: 1 - sum 2/m^2 exp(-m^2 T_v)."""
    m = (2 * np.arange(terms) + 1) * np.pi / 2
    return 1 - np.sum(2 / m ** 2 * np.exp(-np.outer(np.atleast_1d(time_factor), m ** 2)), axis=1)


@pytest.mark.parametrize("n_zones, tolerance", [(10, 0.03), (40, 0.01)])
def test_terzaghi_consolidation(n_zones, tolerance):
    """Load applied undrained (flow held), then consolidation drained at the top: the degree of
    consolidation from the pore pressure and from the settlement follows Terzaghi's series at
    T_v = 0.05, 0.2, 0.5, 1 (c_v = k / (gamma_w (1/M + 1/E_oed)), compressible water)."""
    run = consolidate(n_zones, 10.0, E, NU, M, 1.5e-3, LOAD)
    assert run["p0"] == pytest.approx(M * LOAD / (run["e_oed"] + M), rel=1e-6)      # undrained 1-D loading
    assert run["settlement0"] == pytest.approx(LOAD * 10.0 / (run["e_oed"] + M), rel=1e-5)
    targets = np.array([0.05, 0.2, 0.5, 1.0])
    exact = terzaghi_degree(targets)
    for key in ("u_pressure", "u_settlement"):
        measured = np.interp(targets, run["time_factor"], run[key])
        assert np.abs(measured / exact - 1).max() < tolerance, (key, measured, exact)


def test_large_permeability_gives_the_drained_response():
    """A slow ramp of load on a very permeable column: no excess pore pressure (< 1 % of the
    undrained one) and the drained settlement q H / E_oed within 1 %."""
    height, n = 10.0, 10
    model, flow, e_oed = oedometer(n, height, E, NU, M, 3.0)
    assert model.dt / flow.diffusion_limit() > 20       # a stiff diffusion: many fluid sub-steps
    ramp = 3.0
    loaded = model.mesh.face_sets["zmax"]
    history = []

    class RampLoad:   # compression ramped from 0 to LOAD over ``ramp`` seconds
        def add_force(self, external, time):
            from fvm.core.boundary import lumped_face_vectors
            external -= min(time / ramp, 1.0) * LOAD * lumped_face_vectors(model.x, loaded, model.x.mean(0))
    model.force_conditions.append(RampLoad())
    model.run(ramp, lambda m: history.append(np.abs(flow.pore_pressure).max()))
    model.force_conditions.clear()            # the same final load, as a constant condition
    model.add(Pressure(loaded, LOAD))
    settle(model)
    undrained = M * LOAD / (e_oed + M)
    assert max(history) < 0.01 * undrained
    top = model.mesh.node_sets["zmax"][0]
    assert -model.u[top, 2] == pytest.approx(LOAD * height / e_oed, rel=0.01)


SCHEMES = [("implicit", None), ("explicit", None), ("implicit", 0)]   # (scheme, band entries: 0 = sparse LU)


def _fluid_step(flow, dt, gravity):
    """One fluid step with the skeleton held (zero strain rate)."""
    flow.update(dt, gravity, np.zeros((flow.n_zones, 3, 3)))


@pytest.mark.parametrize("scheme, band", SCHEMES)
def test_steady_seepage_and_darcy_velocity(scheme, band):
    """Inflow q at the base, drained top, gravity: the steady pressure is hydrostatic plus
    gamma_w q / k (H - z) (Darcy), and every zone's Darcy velocity is (0, 0, q); anisotropy along x
    does not change a vertical flow. Implicit (band and sparse LU) and explicit schemes."""
    n, height, k, q = 8, 4.0, 1e-3, 2e-5
    mesh = column(n, (0.5, 0.5, height / n))
    flow = Flow(mesh, 1e8, 1.0, k, anisotropy=(5.0, 1.0, 1.0), scheme=scheme)
    flow.max_band_entries = flow.max_band_entries if band is None else band
    model = Model(mesh, LinearElastic.from_young(E, NU), RHO, hydro=flow)
    model.add(Drained(mesh.face_sets["zmax"], 0.0), Inflow(mesh.face_sets["zmin"], q))
    z = mesh.zone_centroids()[:, 2]
    flow.initialize(np.zeros(n))
    limit = flow.diffusion_limit()
    for _ in range(400):   # the fluid alone (skeleton held): relax to the steady state
        _fluid_step(flow, 200 * limit, model.gravity)
    expected = flow.gamma_w * (1 + q / k) * (height - z)
    assert np.allclose(flow.pore_pressure, expected, rtol=1e-9, atol=1e-9 * expected.max())
    velocity = flow.darcy_velocity(model.gravity)
    assert np.allclose(velocity, [0.0, 0.0, q], rtol=1e-8, atol=1e-8 * q)


@pytest.mark.parametrize("scheme, band", SCHEMES)
def test_inflow_is_stored_exactly_where_nothing_drains(scheme, band):
    """Mass balance of a closed box (skeleton held) fed through one face: sum V dp / M = Q t; the
    implicit step's band LU (bandwidth 6 here) and sparse LU give the same pressures."""
    mesh = box(3, 2, 4, size=(1.5, 1.0, 2.0))
    flow = Flow(mesh, 5e8, 1.0, np.linspace(1e-4, 1e-3, mesh.n_zones), scheme=scheme)
    flow.max_band_entries = flow.max_band_entries if band is None else band
    model = Model(mesh, LinearElastic.from_young(E, NU), RHO, hydro=flow)
    model.add(Inflow(mesh.face_sets["xmin"], 1e-5))
    flow.initialize(np.zeros(mesh.n_zones))
    dt = flow.diffusion_limit()
    for _ in range(500):
        _fluid_step(flow, 0.9 * dt, model.gravity)
    stored = np.sum(mesh.zone_volumes() * flow.pore_pressure / 5e8)
    assert stored == pytest.approx(1e-5 * 1.0 * 2.0 * 500 * 0.9 * dt, rel=1e-10)
    assert np.ptp(flow.pore_pressure) > 0                      # the pressure front is not uniform
    if scheme == "implicit":
        assert (flow._factors[-1] == 6) if band is None else len(flow._factors) == 4   # band / sparse path taken
        other = Flow(mesh, 5e8, 1.0, np.linspace(1e-4, 1e-3, mesh.n_zones))
        other.max_band_entries = 0 if band is None else other.max_band_entries
        Model(mesh, LinearElastic.from_young(E, NU), RHO, hydro=other).add(Inflow(mesh.face_sets["xmin"], 1e-5))
        other.initialize(np.zeros(mesh.n_zones))
        for _ in range(500):
            _fluid_step(other, 0.9 * dt, model.gravity)
        assert np.allclose(other.pore_pressure, flow.pore_pressure, rtol=1e-12, atol=0)


# -- through the config: k = 0 is undrained bit for bit, hydrostatic rest, errors ------------------
BASE = (REPO / "configs" / "column_elastic.toml").read_text().replace('direction = "x"', 'direction = "z"')


def parse(water="", mesh=None, text=BASE):
    if mesh is not None:
        text = text.replace("zones = 10\nzone_size = [1.0, 1.0, 1.0]", mesh)
    text = text.replace("biot_coefficient = 1.0\n", "biot_coefficient = 1.0\n" + water)
    return config.parse(tomllib.loads(text), base_dir=REPO / "configs")


def ready_to_shake(c, scheme=None):
    """The config's model at equilibrium with its base motion attached (``scheme``: the flow's)."""
    model = build_model(c)
    if scheme is not None:
        model.hydro.scheme = scheme
    model.solve_equilibrium(c.equilibrium.ratio, c.equilibrium.max_steps)
    attach_base_motion(model, prepare_motion(c), c)
    return model


def shaken(c, steps):
    model = ready_to_shake(c)
    model.run(np.inf, steps=steps, dt_refresh=100)
    return model


def test_zero_permeability_is_the_undrained_run_bit_for_bit():
    """Vertical shaking (pore pressure moves): drainage = "flow" with k = 0 (drained top) gives the
    undrained arrays exactly; a tiny k departs from them continuously."""
    undrained = shaken(parse(), 600)
    zero = shaken(parse('drainage = "flow"\npermeability = 0.0\ndrained = ["zmax"]\n'), 600)
    assert np.ptp(undrained.pore_pressure()) > 1e3
    for name in ("pore_pressure", "effective_stress", "v", "u", "strain", "internal_force"):
        a = undrained.pore_pressure() if name == "pore_pressure" else getattr(undrained, name)
        b = zero.pore_pressure() if name == "pore_pressure" else getattr(zero, name)
        assert np.array_equal(a, b), name
    tiny = shaken(parse('drainage = "flow"\npermeability = 1e-12\ndrained = ["zmax"]\n'), 600)
    difference = np.abs(tiny.pore_pressure() - undrained.pore_pressure()).max()
    assert 0 < difference < 1e-6 * np.abs(undrained.pore_pressure()).max()


def test_hydrostatic_column_stays_at_rest_with_flow():
    """Gravity drives no flow through a hydrostatic column drained at the water table."""
    c = parse('drainage = "flow"\npermeability = 1e-3\ndrained = ["zmax"]\n')
    model = build_model(c)
    p0 = model.pore_pressure().copy()
    model.solve_equilibrium(c.equilibrium.ratio, c.equilibrium.max_steps)
    model.run(np.inf, steps=2000)
    assert np.allclose(model.pore_pressure(), p0, rtol=1e-9, atol=1e-9 * p0.max())
    z = model.mesh.zone_centroids()[:, 2]
    assert np.allclose(p0, 1000.0 * GAMMA_G * (10.0 - z))


@pytest.mark.parametrize("water, message", [
    ('drainage = "darcy"\n', 'drainage = \'darcy\': must be one of undrained, flow'),
    ('permeability = 1e-4\n', 'permeability = 0.0001: needs drainage = "flow"'),
    ('drainage = "flow"\n', "permeability is missing"),
    ('drainage = "flow"\npermeability = -1e-4\n', "permeability = -0.0001: must be 0 or in the plausible range "
                                                  "[1e-12, 1] m/s"),
    ('drainage = "flow"\npermeability = 3.0\n', "permeability = 3.0: must be 0 or in the plausible range"),
    ('drainage = "flow"\npermeability = [1e-4, 2e-4]\n',
     "permeability = [0.0001, 0.0002]: a list needs one value per zone (10"),
    ('drainage = "flow"\npermeability = 1e-4\ndrained = ["top"]\n', "drained = ['top']: must be a list of face "
                                                                    "sets among xmin"),
    ('drainage = "flow"\npermeability = 1e-4\ninflow = {zmin = 2.0}\n', "inflow.zmin = 2.0: must be a flux in "
                                                                        "[-1, 1] m/s"),
    ('drainage = "flow"\npermeability = 1e-4\npermeability_anisotropy = [1, 0, 1]\n',
     "permeability_anisotropy = [1, 0, 1]: must be three factors"),
])
def test_config_errors_name_key_value_and_range(water, message):
    with pytest.raises(ConfigError, match="^\\[water\\] " + _escape(message)):
        parse(water)


def test_the_explicit_reference_rejects_too_many_substeps_the_implicit_step_runs():
    """k = 1 m/s on 0.2 m zones with M = 2 GPa, undamped: diffusion limit dx^2 / (3 c) far below the
    mechanical step. The implicit default builds (start-up line with the ratio); the explicit
    reference scheme's sub-step count exceeds 1000 and its error gives the sub-steps, both times, c
    and the ways out."""
    from fvm.core.flow import SubstepError
    from fvm.site.column import describe_flow
    undamped = BASE.replace('kind = "rayleigh"\nratio = 0.02\nfrequency = 5.0', 'kind = "none"')
    model = build_model(parse('drainage = "flow"\npermeability = 1.0\ndrained = ["zmax"]\n',
                              mesh="zones = 50\nzone_size = [0.2, 0.2, 0.2]", text=undamped))
    line = describe_flow(model)
    assert " = 1.49e+03: one implicit (backward-Euler) fluid step per mechanical step" in line, line
    model.hydro.scheme = "explicit"
    with pytest.raises(SubstepError) as info:
        model.hydro.substeps(model.dt)
    text = str(info.value)
    n = int(text.split("flow: ")[1].split()[0])
    assert n > 1000
    assert "diffusion limit" in text and "c = k M / gamma_w up to 2.04e+05 m2/s" in text
    assert "coarser mesh" in text and "biot_modulus" in text


def test_flow_needs_the_water_table_at_the_surface():
    text = BASE.replace("table = 10.0", "table = 8.0")
    with pytest.raises(ConfigError, match=r"^\[water\] table = 8: drainage = \"flow\" needs the water table"):
        build_model(parse('drainage = "flow"\npermeability = 1e-4\n', text=text))


def _escape(text):
    import re
    return re.escape(text)


def test_results_carry_pore_pressure_flux_and_ru(tmp_path):
    """A short flowing run through the CLI path: r_u and the Darcy flux in results.h5 agree with
    the recorded pore pressures (1-D Darcy between zone centres, the faces averaged per zone);
    the XDMF and the r_u-profile figure carry them."""
    from fvm.app import run
    from fvm.io import results
    k = 1e-2
    cfg = tmp_path / "flow.toml"
    cfg.write_text(BASE.replace("output_interval = 0.005", "output_interval = 0.005\nduration = 0.3").replace(
        "biot_coefficient = 1.0\n", f'biot_coefficient = 1.0\ndrainage = "flow"\npermeability = {k}\n'
                                    'drained = ["zmax"]\n'))
    out = run.run(cfg, tmp_path / "out")
    d = results.read(out / "results.h5")
    p, q = d["zones/pore_pressure"], d["zones/darcy_flux"]
    sv0 = -d["zones/effective_stress"][0, :, 2, 2]
    assert np.allclose(d["zones/excess_pore_pressure_ratio"], (p - p[0]) / sv0, rtol=1e-12, atol=0)
    assert np.abs(d["zones/excess_pore_pressure_ratio"]).max() > 1e-3
    gamma = 1000.0 * GAMMA_G
    face = -k / gamma * (np.diff(p, axis=1) / 1.0 + gamma)             # interior faces, up positive
    top = -k / gamma * ((0.0 - p[:, -1]) / 0.5 + gamma)                # drained surface at p = 0
    faces = np.concatenate([np.zeros((len(p), 1)), face, top[:, None]], axis=1)
    assert np.allclose(q[..., 2], 0.5 * (faces[:, :-1] + faces[:, 1:]), rtol=1e-9, atol=1e-12 * np.abs(q).max())
    assert np.abs(q[..., :2]).max() < 1e-12 * np.abs(q).max()
    xdmf = (out / "zones.xdmf").read_text()
    assert 'Name="darcy_flux"' in xdmf and 'Name="excess_pore_pressure_ratio"' in xdmf
    assert (out / "figures" / "ru_profiles.png").stat().st_size > 10_000


def test_a_flowing_run_continues_from_its_state_bit_for_bit():
    """Model.state / restore (what checkpoints hold) carry the flowing pore pressure: a model rebuilt
    from the config and restored continues exactly as the unbroken one."""
    c = parse('drainage = "flow"\npermeability = 1e-2\ndrained = ["zmax"]\n')
    unbroken = shaken(c, 300)
    state = unbroken.state()
    unbroken.run(np.inf, steps=300, dt_refresh=100)
    resumed = build_model(c)
    resumed.restore(state)
    attach_base_motion(resumed, prepare_motion(c), c, resumed=True)
    resumed.run(np.inf, steps=300, dt_refresh=100)
    assert resumed.dt / resumed.hydro.diffusion_limit() > 1        # k = 1e-2 m/s: a stiff diffusion
    for name in ("v", "u", "effective_stress"):
        assert np.array_equal(getattr(unbroken, name), getattr(resumed, name)), name
    assert np.array_equal(unbroken.pore_pressure(), resumed.pore_pressure())


def _soft_free_column(k, safety=None, scheme="implicit", duration=2.0):
    """The soft column of the coupled-stability limit (docs/flow.md): G 5 MPa, lateral total stress
    constant (lateral = "pressure"), drained top, vertical record at 0.001 g; (history rows of time,
    excess pore pressure per zone and surface vertical acceleration; the model)."""
    soft = BASE.replace("shear_modulus = 80e6", "shear_modulus = 5e6").replace("pga = 0.8", "pga = 0.001")
    soft = soft.replace('lateral = "tied"', 'lateral = "pressure"')
    if safety is not None:
        soft = soft.replace("output_interval = 0.005", f"output_interval = 0.005\ntime_step_safety = {safety}")
    c = parse(f'drainage = "flow"\npermeability = {k}\ndrained = ["zmax"]\n', text=soft)
    model = ready_to_shake(c, scheme)
    p0, top, rows = model.pore_pressure().copy(), model.mesh.node_sets["zmax"][0], []
    model.run(duration, lambda m: rows.append((m.state_time(), *(m.pore_pressure() - p0), m.acceleration[top, 2])),
              dt_refresh=100)
    return np.array(rows), model


def test_the_explicit_split_diverges_on_a_soft_free_sided_column():
    """The former scheme (explicit fluid sub-steps at fixed strain, then the undrained increment) on
    the soft free-sided column at dt / diffusion limit ~3: the period-2 mode of the top zone grows
    and the run stops with FlowDivergence naming the ratio (docs/flow.md, coupled stability)."""
    from fvm.core.flow import FlowDivergence
    with pytest.raises(FlowDivergence, match=r"dt / diffusion limit 3\.\d+, explicit, 4 sub-steps\): the coupled"):
        _soft_free_column(1e-2, scheme="explicit", duration=0.5)


@pytest.mark.parametrize("k", [3e-3, 1e-2])
def test_soft_free_sided_column_is_stable_and_matches_a_converged_reference(k):
    """The implicit step at the normal dt (dt / diffusion limit 0.94 and 3.1, where the explicit split
    diverged) stays bounded over the ~3900 steps of 2 s of shaking and follows the explicit split run
    at a ninth of the time step (ratio <= 0.35: stable and converged, docs/flow.md): NRMSE of
    the excess pore pressure of the top and a mid-depth zone and of the surface acceleration < 1.5 %
    (measured 0.16 to 0.40 %), peaks within 2 %."""
    rows, model = _soft_free_column(k)
    assert model.dt / model.hydro.diffusion_limit() > 0.9 and model.n_steps > 3800
    reference, slow = _soft_free_column(k, safety=0.1, scheme="explicit")
    assert slow.dt / slow.hydro.diffusion_limit() < 0.36
    grid = np.arange(0.01, 2.0, 0.005)
    for col in (10, 5, 11):                         # top zone, zone 5, surface acceleration
        a, b = (np.interp(grid, r[:, 0], r[:, col]) for r in (rows, reference))
        peak = np.abs(b).max()
        assert peak > 0
        assert np.sqrt(np.mean((a - b) ** 2)) / peak < 0.015, col
        assert np.abs(a).max() == pytest.approx(peak, rel=0.02), col


@pytest.mark.parametrize("scheme", ["implicit", "explicit"])
def test_p2psand_gravel_column_at_a_tiny_pga_stays_at_rest(scheme):
    """Where the limit was first seen: the paper's P2PSand Dr 60 % column (lateral = "pressure"),
    k = 1e-2 m/s (dt / diffusion limit 3.0), the record at 0.001 g. The implicit step keeps every
    zone's p' within 0.1 % of p'0 over 0.5 s (~1000 steps); with the explicit split a zone's p' falls
    below half its p'0 within that time (then FlowDivergence; the study run's top zone went to 0)."""
    from fvm.core.flow import FlowDivergence
    from fvm.material.measures import mean_stress

    class Fell(Exception):
        pass

    c = config.load(REPO / "configs" / "column_p2psand_dr60.toml", overrides=(
        'water.drainage="flow"', "water.permeability=0.01", 'water.drained=["zmax"]', "motion.pga=0.001"))
    model = ready_to_shake(c, scheme)
    p0 = mean_stress(model.effective_stress).copy()
    low = p0.copy()
    assert model.dt / model.hydro.diffusion_limit() > 2.9

    def watch(m):
        np.minimum(low, mean_stress(m.effective_stress), out=low)
        if not np.all(low > 0.5 * p0):
            raise Fell
    if scheme == "explicit":
        with pytest.raises((Fell, FlowDivergence)):
            model.run(0.5, watch, dt_refresh=100)
        return
    model.run(0.5, watch, dt_refresh=100)
    assert model.n_steps > 900 and np.all(low > 0.999 * p0), (low / p0).min()
