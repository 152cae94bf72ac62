"""Every study of the ``studies`` package runs (issue 26): its command line with tiny arguments (a cycle, a
few steps, a one-zone column), and what it writes has the keys its docs name and finite values. The
numbers themselves are the studies' business (docs/*.md); these runs only keep the code from rotting.
In-process (``main(argv)``) where the study leaves no global state behind, else ``python -m studies.X``.
"""
import importlib
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import DATA, REPO

from fvm.lab.element_test import COLUMNS, read_columns

# the default DEM column cut to its top zone: the shipped packing of the full column's zone 10 serves it
ONE_DEM_ZONE = ["mesh.zones=1", "water.table=1.0", "equilibrium.max_steps=10"]


def main(name: str, *args) -> None:
    importlib.import_module(f"studies.{name}").main([str(a) for a in args])


def finite(*values) -> bool:
    return all(v is not None and math.isfinite(v) for v in values)


def test_every_study_has_a_smoke_test():
    """A module added to studies/ gets its smoke test here (or says why it has none)."""
    source = (REPO / "tests" / "test_studies_smoke.py").read_text()
    covered_elsewhere = {"rows": "a helper, run by rev_column_states and rev_critical_state",
                         "options": "a helper, run by record_comparison and reload_sensitivity",
                         "mpi_check": "tests/test_rev_pool.py::test_mpi_backend_equals_local_pool",
                         "packing_fingerprint": "test_packing_fingerprint below (slow)"}
    for path in sorted((REPO / "studies").glob("*.py")):
        name = path.stem
        if name != "__init__" and name not in covered_elsewhere:
            assert f'"{name}"' in source or f'studies.{name}"' in source, f"studies/{name}.py has no smoke test"


def test_cyclic_acceptance_and_its_figures(tmp_path):
    main("cyclic_acceptance", "--smoke", "--out", tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert sorted(summary) == ["cyclic_Dr0.59_CSR0.163_dq0.002", "cyclic_Dr0.66_CSR0.147_dq0.002"]
    for key, s in summary.items():
        assert set(s["events"]) == {"N_liquefaction", "N_DA_0.01", "N_DA_0.02", "N_DA_0.05", "N_DA_0.09", "N_SA_0.09"}
        assert s["cycles_run"] == pytest.approx(1.0, abs=0.01) and s["steps"] > 0
        assert finite(s["p_min_over_p0"], s["servo_error"]) and 0 < s["p_min_over_p0"] < 1 and s["servo_error"] < 0.01
        assert finite(s["p_end_of_cycle"][0]) and s["p_end_of_cycle"][1] is None   # one cycle run
        cols, meta = read_columns(tmp_path / f"{key}.h5")
        assert set(COLUMNS) <= set(cols) and np.isfinite(cols["q"]).all() and meta["engine"] == "P2PSand"
    for case in ("cyclic_Dr0.59_CSR0.163", "cyclic_Dr0.66_CSR0.147"):
        assert (tmp_path / f"{case}.png").stat().st_size > 0
    main("plot_element", tmp_path / "cyclic_Dr0.59_CSR0.163_dq0.002.h5", "--out", tmp_path / "element.png")
    assert (tmp_path / "element.png").stat().st_size > 0


def test_p2psand_acceptance(tmp_path):
    main("p2psand_acceptance", "--smoke", "--out", tmp_path)
    summary = json.loads((tmp_path / "figures" / "p2psand" / "summary.json").read_text())
    from studies.p2psand_acceptance import MONOTONIC
    for name in MONOTONIC:
        s = summary[name]
        assert finite(s["peak_eta"], s["end_p"], s["Dr_end"], s["servo_error"]) and s["peak_eta"] > 0
        assert (tmp_path / "element" / "p2psand" / f"{name}.h5").is_file()
    assert summary["cyclic_Dr0.59_CSR0.163_dq0.002"]["cycles_run"] == pytest.approx(0.5, abs=0.01)
    assert len(list((tmp_path / "figures" / "p2psand").glob("*.png"))) == 4


def test_liquefaction_curve(tmp_path):
    main("liquefaction_curve", "--dr", 0.3, "--csr", 0.4, 0.25, 0.1, "--max-cycles", 1, "--p0", 60e3, "--out", tmp_path)
    points = json.loads((tmp_path / "summary.json").read_text())["0.3"]["points"]
    assert [c for c, _ in points] == [0.4, 0.25, 0.1]          # scanned down, stopped after two misses
    assert finite(points[0][1]) and 0 < points[0][1] <= 1 and points[1][1] is None and points[2][1] is None
    assert (tmp_path / "liquefaction_curve.png").stat().st_size > 0


def test_opensees_reference(tmp_path, capsys):
    pytest.importorskip("openseespy")
    out = tmp_path / "bench.json"
    main("opensees_reference", "--smoke", "--compare", "--no-figure", "--outdir", tmp_path, "--out", out)
    bench = json.loads(out.read_text())
    assert finite(bench["updates_per_s"], bench["steps_per_s"]) and bench["updates_per_s"] > 0
    stdout = capsys.readouterr().out
    rms = [float(line.split("nRMS q ")[1].split(",")[0]) for line in stdout.splitlines() if "nRMS q" in line]
    assert len(rms) == 2 and max(rms) < 0.01, stdout     # the project's DM04 on OpenSees's curves
    curve = np.loadtxt(tmp_path / "drained_e0.735_p100kPa.csv", delimiter=",", skiprows=2)
    assert np.isfinite(curve).all() and curve[-1, 0] == pytest.approx(0.02, rel=0.01)


def test_dm04_column_opensees(tmp_path):
    pytest.importorskip("openseespy")
    main("dm04_column_opensees", "--cases", "floor", "--duration", 0.05, "--out", tmp_path)
    floor = json.loads((tmp_path / "dm04_column_opensees.json").read_text())["floor"]
    assert {"host_vs_opensees", "opensees_dt_vs_half", "host_dt_vs_half", "profile"} <= set(floor)
    assert set(floor["profile"]) == {"host", "host_half", "peer", "peer_half"}
    assert all(finite(*p["p_min_ratio"]) for p in floor["profile"].values())


def test_flow_verification(tmp_path):
    pytest.importorskip("openseespy")
    main("flow_verification", "--smoke", "--out", tmp_path)
    assert (tmp_path / "flow_terzaghi.png").stat().st_size > 0


def test_flow_coupled_stability(capsys):
    main("flow_coupled_stability", "--smoke")
    row = capsys.readouterr().out.splitlines()[1].split("|")
    explicit, implicit = float(row[5].split()[0]), float(row[6])
    assert explicit > 1.0 and implicit == pytest.approx(1.0, abs=1e-3)   # docs/flow.md: the split grows, implicit not


def test_flow_column_study(tmp_path):
    main("flow_column_study", "--configs", "column_p2psand_dr25.toml", "--cases", "undrained", "gravel k 1e-2",
         "--reconsolidation", 0.01, "--set", "run.duration=0.05", "--out", tmp_path)
    rows = json.loads((tmp_path / "flow_column_study.json").read_text())
    assert [r["case"] for r in rows] == ["undrained", "gravel k 1e-2"] and rows[1]["scheme"] == "implicit"
    for r in rows:
        assert len(r["peak_ru"]) == len(r["depth_m"]) == 10
        assert finite(*r["p_min_over_p0"], r["settlement_after_reconsolidation_m"], r["top_zone_peak_abs_strain"])


def test_record_comparison_then_compare_runs(tmp_path, capsys):
    main("record_comparison", REPO / "configs" / "column_default_p2psand.toml", "--out", tmp_path,
         "--set", "run.duration=0.02", "--no-figures")
    figures = json.loads((tmp_path / "records.json").read_text())
    assert len(figures) == 2 and (tmp_path / "records.png").is_file()
    for f in figures.values():
        assert len(f["peak_acceleration_g"]) == len(f["node_depth"]) and finite(*f["peak_ru"], f["top_zone_max_strain"])
    capsys.readouterr()
    main("compare_runs", tmp_path / "RSN765_LOMAP_G01090", tmp_path / "RSN763_LOMAP_GIL067")
    table = capsys.readouterr().out.splitlines()
    assert len(table) == 4 and "final p'/p'0, bottom to top" in table[0]


def test_reload_sensitivity(tmp_path):
    """In its own process: it patches fvm.app.checkpoint's schedule. A P2PSand reload is exact."""
    config = REPO / "configs" / "column_default_p2psand.toml"
    subprocess.run([sys.executable, "-m", "studies.reload_sensitivity", str(config), "--at", "0.01", "--out", str(tmp_path),
                    "--set", "run.duration=0.02", "--no-figures"], cwd=REPO, check=True, capture_output=True)
    report = json.loads((tmp_path / "reload_sensitivity.json").read_text())
    assert report["identical_before_reload"] and len(report["p_max_diff_over_p0_per_zone"]) == 10
    assert report["surface_acceleration_max_diff_over_peak"] == 0.0


def test_cpu_sensitivity(tmp_path):
    main("cpu_sensitivity", "--smoke", "--out", tmp_path)
    report = json.loads((tmp_path / "cpu_sensitivity.json").read_text())
    assert list(report) == ["openblas-haswell"]
    keys = {"driver_q", "driver_p", "fvm_q", "fvm_p", "column_surface_acc", "column_p"}
    assert set(report["openblas-haswell"]) == keys and finite(*report["openblas-haswell"].values())
    assert max(report["openblas-haswell"].values()) < 1e-6     # docs/reproducibility.md: round-off only


@pytest.mark.yade
def test_rev_cyclic(tmp_path):
    main("rev_cyclic", "--case", "cyclic_Dr0.59_CSR0.163", "--max-cycles", 0.01, "--out", tmp_path)
    s = json.loads((tmp_path / "summary.json").read_text())["cyclic_Dr0.59_CSR0.163"]
    assert s["e0"] == pytest.approx(0.764) and s["steps"] > 0 and finite(s["p_min_over_p0"], s["servo_error"])
    assert "p2psand_events" in s and (tmp_path / "cyclic_Dr0.59_CSR0.163.png").is_file()
    cols, meta = read_columns(tmp_path / "cyclic_Dr0.59_CSR0.163.h5")
    assert meta["engine"] == "rev_yade" and np.isfinite(cols["p"]).all()


@pytest.mark.yade
@pytest.mark.slow
def test_rev_engine_check_of_a_tree_against_itself(tmp_path):
    """Slow: two fresh processes (YADE, P2PSand and a figure each), 9 s of CPU, a third of the file's."""
    main("rev_engine_check", "--ref", REPO, "--cycles", 0.005, "--out", tmp_path)
    check = json.loads((tmp_path / "check.json").read_text())["seeds"]["1"]
    assert check["bit_identical"] and check["datasets"] > 10 and check["max_dp_over_p0"] == 0.0


@pytest.mark.yade
def test_rev_column_states(tmp_path, capsys):
    main("rev_column_states", "--zones", 10, "--max-strain", 2.5e-4, "--out", tmp_path)
    (row,) = [json.loads(x) for x in (tmp_path / "rows.jsonl").read_text().splitlines()]
    assert row["packing"]["key"] == "d95483e52e8250d7bfb3" and row["max_strain"] == 2.5e-4   # the shipped zone 10
    for direction in ("compression", "extension"):
        assert finite(row[direction]["p_min"], row[direction]["q_end"])
    capsys.readouterr()
    main("rev_column_states", "--out", tmp_path, "--report")
    assert "| 10 (4.66 kPa), e0 0.76 |" in capsys.readouterr().out
    # compacted at its own stress, as the default column: the column's shipped zone 10 packing of that floor
    main("rev_column_states", "--zones", 10, "--max-strain", 2.5e-4, "--compaction-floor", 0, "--out", tmp_path)
    rows = [json.loads(x) for x in (tmp_path / "rows.jsonl").read_text().splitlines()]
    assert len(rows) == 2 and rows[1]["packing"]["key"] == "8ec9fee5c899792651a4" and rows[1]["compaction_floor"] == 0


@pytest.mark.yade
def test_rev_calibration(tmp_path, capsys):
    main("rev_calibration", "--porosity", 0.388, "--max-strain", 1.2e-3, "--increment", 4e-4, "--out", tmp_path)
    rows = {r["model"]: r for r in (json.loads(x) for x in (tmp_path / "rows.jsonl").read_text().splitlines())}
    assert sorted(rows) == ["DM04", "P2PSand", "REV N 300 x 100"]
    assert abs(rows["REV N 300 x 100"]["packing"]["e"] - 0.634) < 0.01      # the porosity asked for, n 0.388
    for r in rows.values():
        assert finite(r["eta_peak"], r["E50"], r["eps_v_end"]) and r["q_peak"] > 0
    capsys.readouterr()
    main("rev_calibration", "--out", tmp_path, "--report")
    assert "| 0.634 (0.388) | DM04 |" in capsys.readouterr().out and (tmp_path / "calibration.png").stat().st_size > 0


@pytest.mark.yade
def test_rev_critical_state(tmp_path):
    main("rev_critical_state", "--p", 100, "--e0", 0.65, "--scale", 10, "--max-strain", 2e-3, "--increment", 4e-4,
         "--cs-window", 1e-3, 2e-3, "--out", tmp_path)
    (row,) = [json.loads(x) for x in (tmp_path / "rows.jsonl").read_text().splitlines()]
    assert finite(row["e_cs"], row["p_cs"], row["M"], row["dilatancy_end"]) and row["p_cs"] > 100e3


@pytest.mark.yade
def test_rev_first_unloading(tmp_path):
    main("rev_first_unloading", "--packings", "d95483e52e8250d7bfb3:9", "--max-strain", 2e-4, "--out", tmp_path / "u.json")
    (row,) = json.loads((tmp_path / "u.json").read_text())
    assert row["reached"] and 0 <= row["p_over_p0_at_q0"] < 1 and 0 < row["contacts_lost"] < 1
    assert finite(row["z_mech_before"], row["z_mech_after"], row["eps_a_to_q0"])


@pytest.mark.yade
def test_dem_column_variants(tmp_path):
    main("dem_column_variants", "--variants", "default", "--out", tmp_path, "--set", "run.duration=0.002",
         "--set", "material.workers=1", *[x for s in ONE_DEM_ZONE for x in ("--set", s)])
    metrics = json.loads((tmp_path / "default" / "metrics.json").read_text())
    (named,) = metrics["packings (zone: key, e, z mechanical)"]
    key = named.split()[1]   # the top zone's packing: shipped, so the smoke run loaded it
    assert named.startswith("0: ") and list((REPO / "data" / "packings").glob(f"{key}*.scene.gz")), named
    assert finite(*metrics["final p'/p'0 (bottom to top)"], metrics["top zone max |eps_a| (%)"])


@pytest.mark.yade
def test_rev_replay_column_replays_the_columns_own_rev(tmp_path, capsys):
    """The one-zone DEM column for 0.02 s, then its zone replayed decoupled on the same REV: the very
    packing the column loaded, and the column's p' again (within 1e-3 p'0 at the start: the replay
    starts from the packing, the column's first row after its equilibrium steps; within 1 % after it:
    the run's rate held over each row's 10 steps, not step by step)."""
    from fvm.app import run
    from fvm.io.plots import provenance
    from fvm.io import results
    column = run.run(REPO / "configs/column_default_dem.toml", tmp_path / "col", figures=False,
                     overrides=[*ONE_DEM_ZONE, "run.duration=0.02", "material.workers=1"])
    main("rev_replay_column", column, "--zones", 0, "--out", tmp_path / "replay")
    (row,) = [json.loads(x) for x in (tmp_path / "replay" / "rows.jsonl").read_text().splitlines()]
    (origin,) = provenance(results.read(column / "results.h5"))
    assert row["packing"]["key"] == origin["key"] and len(row["p"]) == len(row["column_p"]) > 3
    p, own = np.array(row["p"]), np.array(row["column_p"])
    assert np.abs(p - own).max() < 0.01 * own[0] and abs(p[0] - own[0]) < 1e-3 * own[0]
    capsys.readouterr()
    main("rev_replay_column", "--out", tmp_path / "replay", "--report")
    assert "| 0 | 300, x100, k0, 1; " + origin["key"][:8] in capsys.readouterr().out


@pytest.mark.yade
def test_dem_hourglass_moduli(tmp_path):
    main("dem_hourglass_moduli", "--out", tmp_path, "--relax", 50, "--set", *ONE_DEM_ZONE)
    r = json.loads((tmp_path / "dem_hourglass_moduli.json").read_text())
    for k in ("K", "G", "M"):
        assert len(r[f"{k}_affine_mpa"]) == len(r[f"{k}_probe_mpa"]) == 1 and finite(*r[f"{k}_affine_over_probe"])
    assert r["G_affine_over_probe"][0] > 1     # the affine bound above the probed tangent


@pytest.mark.yade
@pytest.mark.slow
def test_packing_fingerprint(capsys):
    """Prepares the reference packing afresh (about 15 s): the same check as tests/test_packing_fingerprint.py,
    through the command line that rewrites the reference."""
    main("packing_fingerprint")
    out = capsys.readouterr().out
    got = json.loads(out[out.index("{\n"):])    # after the preparation's log lines
    ref = json.loads((DATA / "reference" / "packing_fingerprint.json").read_text())
    assert got["fingerprint"] == ref["fingerprint"]
