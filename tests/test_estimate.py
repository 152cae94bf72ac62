"""``python -m fvm estimate CONFIG --cores K`` (fvm.app.estimate, rev_yade.cost): the step counts
and the macro dt are those a real run prints; time scales with the cores as the pool deals the
zones; bad input is named."""
import re
import subprocess
import sys

import numpy as np
import pytest

from conftest import DATA, REPO
from fvm.app import cli, run
from fvm.app.estimate import estimate
from fvm.material.registry import available_engines, cost_model_of
from run_helpers import dem3_config

ELASTIC = f"""
[run]
engine = "elastic"
duration = 0.06
output_interval = 0.005
[mesh]
zones = 4
[material]
shear_modulus = 80e6
poisson = 0.3
[water]
table = 4.0
biot_modulus = 2e9
[motion]
file = "{DATA / 'ground_motions' / 'RSN765_LOMAP_G01090.AT2'}"
pga = 0.8
strongest = 2.0
[damping]
kind = "rayleigh"
ratio = 0.02
frequency = 5.0
[soil]
density = 2000.0
k0 = 0.5
"""


def printed(stderr: str) -> dict:
    """What a run printed: equilibrium steps, macro steps and dt, DEM steps."""
    out = {"equilibrium": int(re.search(r"equilibrium after (\d+) steps", stderr).group(1))}
    m = re.search(r"shaking: (\d+) macro steps of ([0-9.e+-]+) s", stderr)
    out["macro_steps"], out["dt"] = int(m.group(1)), m.group(2)
    m = re.search(r"(\d+) REVs x (\d+) DEM steps/macro step = ([0-9.e+]+) DEM steps", stderr)
    if m:
        out["revs"], out["n_sub"], out["dem_steps"] = int(m.group(1)), int(m.group(2)), m.group(3)
    return out


def test_elastic_estimate_counts_the_steps_the_run_takes(tmp_path, capfd):
    cfg = tmp_path / "elastic.toml"
    cfg.write_text(ELASTIC)
    e = estimate(cfg, cores=4)
    run.run(cfg, tmp_path / "out")
    got = printed(capfd.readouterr().err)
    assert e["macro_steps"] == got["macro_steps"] and f"{e['dt']:.3e}" == got["dt"]
    assert e["equilibrium_steps"] == got["equilibrium"]   # run for real in the estimate (in-process engine)
    assert e["dem_steps"] == 0 and e["phases"]["shaking_s"] > 0
    assert estimate(cfg, cores=1)["macro_steps"] == e["macro_steps"]


@pytest.mark.yade
def test_dem_estimate_gives_the_dt_and_step_counts_a_short_run_prints(tmp_path, capfd):
    """The 3-zone DEM column (cached packings): the estimate's macro dt, macro steps, DEM steps
    per macro step and equilibrium steps are the run's."""
    cfg = dem3_config(tmp_path, "dem3")
    e = estimate(cfg, cores=2)
    assert all(z["cached"] for z in e["zones"])
    capfd.readouterr()
    run.run(cfg, tmp_path / "out")
    got = printed(capfd.readouterr().err)
    assert f"{e['dt']:.3e}" == got["dt"] and e["macro_steps"] == got["macro_steps"]
    assert len(e["zones"]) == got["revs"] and int(np.mean([z["n_sub"] for z in e["zones"]])) == got["n_sub"]
    assert f"{e['dem_steps_per_step'] * e['macro_steps']:.3g}" == got["dem_steps"]   # the run prints 3 digits
    assert e["equilibrium_steps"] == got["equilibrium"]


def paper_cost(cores, backend="mpi", workers=None, tmp_cache=None):
    """The cost model of the paper's column (10 zones, 7000 spheres) with an empty cache: the law only."""
    from fvm.spec import config
    from fvm.site.column import build_model
    c = config.load(REPO / "configs/column_dem_dr60.toml",
                    overrides=[f'material.backend="{backend}"', f'material.cache_dir="{tmp_cache}"', "run.duration=0.01"]
                    + ([f"material.workers={workers}"] if workers else []))
    cost = cost_model_of(available_engines()[c.engine], c.material, 10, cores)
    cost.law = {**cost.law, "concurrency": 1.0}
    model = build_model(c, material=cost)
    return cost, model.dt


def test_time_scales_with_the_cores_as_the_pool_deals_the_zones(tmp_path):
    per = {}
    for cores in (2, 3, 6, 11, 21):
        cost, dt = paper_cost(cores, tmp_cache=tmp_path)
        p = cost.predict(dt)
        per[cores] = p
        macro = np.array([z["macro_s"] for z in p["zones"]])
        assert not any(z["cached"] for z in p["zones"])
        law = cost.law
        expected = max(macro[cost.zones[w]].sum() for w in range(cost.n_workers) if len(cost.zones[w]))
        assert p["seconds_per_step"] == pytest.approx(expected + law["o0"] + law["o1"] * p["revs_per_worker_max"])
    assert per[2]["workers"] == 1 and per[11]["workers"] == 10 and per[6]["revs_per_worker_max"] == 2
    t = [per[k]["seconds_per_step"] for k in (2, 3, 6, 11, 21)]
    assert t == sorted(t, reverse=True) and t[-1] == t[-2]          # 21 cores: 10 REVs, 10 idle ranks
    assert t[0] / t[3] == pytest.approx(10, rel=0.3)                 # one worker for all vs one REV each
    assert per[2]["dem_steps_per_step"] == per[21]["dem_steps_per_step"] > 10 * 1000
    # local workers beyond the cores share them
    over, dt = paper_cost(2, backend="local", workers=4, tmp_cache=tmp_path)
    p = over.predict(dt)
    macro = np.array([z["macro_s"] for z in p["zones"]])
    assert p["seconds_per_step"] >= macro.sum() / 2


def test_bad_cores_are_rejected_by_name(tmp_path, capsys):
    cfg = tmp_path / "elastic.toml"
    cfg.write_text(ELASTIC)
    for bad in ("0", "-3", "two", "1.5"):
        with pytest.raises(SystemExit) as exc:
            cli.main(["estimate", str(cfg), "--cores", bad])
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert "--cores" in err and bad in err
    with pytest.raises(ValueError, match="--cores = 0"):
        estimate(cfg, cores=0)
    with pytest.raises(ValueError, match="cores = 1: backend 'mpi' needs >= 2"):
        paper_cost(1, tmp_cache=tmp_path)


def test_cli_estimate_prints_the_phases_and_writes_json(tmp_path):
    cfg = tmp_path / "elastic.toml"
    cfg.write_text(ELASTIC)
    proc = subprocess.run([sys.executable, "-m", "fvm", "estimate", str(cfg), "--cores", "2", "--json",
                           str(tmp_path / "e.json")], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    for word in ("macro steps of", "start", "equilibrium", "shaking", "total", "memory"):
        assert word in proc.stdout
    assert (tmp_path / "e.json").read_text().startswith("{")
    bad = subprocess.run([sys.executable, "-m", "fvm", "estimate", str(cfg), "--cores", "2", "--set", "run.duration=-1"],
                         cwd=REPO, capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "duration" in bad.stderr and "-1" in bad.stderr
