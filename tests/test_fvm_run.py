"""Whole runs through the CLI: results survive a kill; runs are reproducible bit for bit.

Checkpoints come on a schedule fixed in simulated time (fvm.app.checkpoint), and each scheduled one
reloads the material from the bytes it wrote; so two runs of a config are bit-identical, and a run
killed at any macro step and resumed is bit-identical to an unbroken one, for every engine (a DEM
scene's reload differs from the live one by round-off: the schedule makes every run reload at the
same steps).
"""
import json
import random
import signal
import time

import numpy as np
import pytest

from column_cases import DEM_MATERIAL
from conftest import DATA
from fvm.io import results
from fvm.app import checkpoint, run
from run_helpers import rows, signal_when, start

CONFIG = f"""
[run]
engine = "{{engine}}"
duration = {{duration}}
output_interval = 0.002
{{schedule}}
[mesh]
zones = 10
[material]
{{material}}
[water]
table = 10.0
biot_modulus = 2e8
[motion]
file = "{DATA / 'ground_motions' / 'RSN765_LOMAP_G01090.AT2'}"
pga = 0.8
strongest = 6.0
[damping]
kind = "rayleigh"
ratio = 0.02
frequency = 5.0
{{extra}}
"""


MATERIALS = {"elastic": "shear_modulus = 30e6\npoisson = 0.3", "p2psand": "relative_density = 0.6",
             "rev_yade": DEM_MATERIAL}
# the DEM runs use the embedded default's packings (same zone stresses) and a short window
EXTRA = {"rev_yade": "[soil]\ndensity = 1950.0\nk0 = 0.5\n[equilibrium]\nratio = 1e-2\nmax_steps = 400"}
# duration (s) and a schedule of about every 20 macro steps (macro dt: 5e-4 s DEM, ~1e-3 s others)
RUNS = {"elastic": (3.0, 0.02), "p2psand": (3.0, 0.02), "rev_yade": (0.04, 0.01)}
ENGINES = ["elastic", "p2psand", pytest.param("rev_yade", marks=pytest.mark.yade)]
COMPARED = ("time", "nodes/acceleration", "nodes/velocity", "nodes/displacement", "zones/effective_stress",
            "zones/strain", "zones/pore_pressure")


def write_config(tmp_path, name, engine, schedule):
    cfg = tmp_path / f"{name}.toml"
    cfg.write_text(CONFIG.format(duration=RUNS[engine][0], schedule=schedule, engine=engine,
                                 material=MATERIALS[engine], extra=EXTRA.get(engine, "")))
    return cfg


def assert_identical(a_dir, b_dir):
    a, b = results.read(a_dir / "results.h5"), results.read(b_dir / "results.h5")
    for key in COMPARED:
        assert a[key].shape == b[key].shape, key
        assert np.array_equal(a[key], b[key]), key


def test_killed_run_leaves_readable_file(tmp_path):
    cfg = write_config(tmp_path, "killed", "elastic", "")
    out = tmp_path / "killed"
    signal_when(start(cfg, out), lambda: rows(out / "results.h5") >= 400)
    data = results.read(out / "results.h5")
    n = len(data["time"])
    assert n >= 400 and np.all(np.diff(data["time"]) > 0)
    for key in ("nodes/acceleration", "zones/effective_stress", "zones/pore_pressure"):
        assert len(data[key]) == n and np.all(np.isfinite(data[key]))
    assert "[motion]" in data["attrs"]["config"]


@pytest.mark.parametrize("engine", ENGINES)
def test_two_runs_with_a_wall_clock_interval_shorter_than_the_run_are_identical(tmp_path, engine):
    """Before the fixed schedule, checkpoints (and so the DEM reloads) fired on wall time."""
    cfg = write_config(tmp_path, "c", engine, "checkpoint_minutes = 0.03")   # 1.8 s; a DEM run: ~15 s
    first, second = run.run(cfg, tmp_path / "first"), run.run(cfg, tmp_path / "second")
    assert_identical(first, second)


@pytest.mark.parametrize("engine", ENGINES)
def test_killed_at_a_random_step_and_resumed_equals_unbroken_run(tmp_path, engine):
    cfg = write_config(tmp_path, "c", engine, f"checkpoint_every = {RUNS[engine][1]}")
    unbroken = run.run(cfg, tmp_path / "unbroken")
    total = rows(unbroken / "results.h5")
    first_checkpoint = int(RUNS[engine][1] / 0.002) + 1
    kill_row = random.Random().randint(first_checkpoint + 1, total - 1)
    out = tmp_path / "broken"
    signal_when(start(cfg, out), lambda: (out / checkpoint.NAME).exists() and rows(out / "results.h5") >= kill_row)
    run.run(None, out, resume=True)
    assert_identical(out, unbroken), f"killed at row {kill_row} of {total}"


def test_sigterm_writes_a_safety_checkpoint_without_perturbing_the_run(tmp_path):
    """A safety save is written without a reload; P2PSand restores exactly, so the resumed run is
    the unbroken one bit for bit; the log says what a safety checkpoint promises."""
    cfg = write_config(tmp_path, "c", "p2psand", "checkpoint_every = 100.0")  # no scheduled checkpoint
    out = tmp_path / "stopped"
    proc = start(cfg, out)
    code = signal_when(proc, lambda: rows(out / "results.h5") >= 600, sig=signal.SIGTERM)
    assert code == 4, proc.stderr.read()
    assert "safety checkpoint" in proc.stderr.read()
    assert checkpoint.header(out / checkpoint.NAME)["exact"] is False
    run.run(None, out, resume=True)
    assert_identical(out, run.run(cfg, tmp_path / "unbroken"))


def test_a_signal_before_shaking_stops_the_run_at_its_first_checkpoint(tmp_path, monkeypatch):
    """SIGUSR1 while the run prepares (here: as it writes the results file's header, after
    equilibrium) used to kill the process (the handler came with shaking); now the run stops at
    the checkpoint that starts the shaking, exact, and resume ends as the unbroken run."""
    import os
    cfg = write_config(tmp_path, "c", "p2psand", "checkpoint_every = 100.0")
    unbroken = run.run(cfg, tmp_path / "unbroken")
    describe = run.describe_motion

    def describe_and_signal(motion):
        os.kill(os.getpid(), signal.SIGUSR1)
        return describe(motion)

    monkeypatch.setattr(run, "describe_motion", describe_and_signal)
    out = tmp_path / "stopped"
    with pytest.raises(run.RunStopped, match="SIGUSR1 before shaking"):
        run.run(cfg, out)
    state = checkpoint.header(out / checkpoint.NAME)
    assert state["exact"] is True and state["rows"] == 1
    monkeypatch.undo()
    run.run(None, out, resume=True)
    assert_identical(out, unbroken)


def test_failure_hint_names_the_run_to_resume_only_when_it_has_a_checkpoint(tmp_path):
    from fvm.app.cli import _after_failure
    first, second = tmp_path / "a", tmp_path / "b"
    for d in (first, second):
        d.mkdir()
        (d / "config.toml").write_text("")
        time.sleep(0.01)
    (first / checkpoint.NAME).write_bytes(b"")          # a finished earlier run of a compare
    assert "nothing to resume" in _after_failure(tmp_path) and str(second) in _after_failure(tmp_path)
    (second / checkpoint.NAME).write_bytes(b"")
    assert f"fvm resume {second}" in _after_failure(tmp_path)


class SlowStart:
    """The elastic engine, but its first two steps take 0.5 s each (as a JIT compilation would)."""

    def validate(self, table):
        pass

    def zone_data(self, table, n_zones):
        return {}

    def build(self, table, n_zones):
        from fvm.material import LinearElastic

        class Material(LinearElastic):
            calls = 0

            def step(self, strain_rate, dt, spin=None):
                Material.calls += 1
                if Material.calls <= 2:
                    time.sleep(0.5)
                return super().step(strain_rate, dt, spin)
        return Material.from_young(50e6, 0.3)


def test_cost_estimate_is_timed_on_warm_steps(tmp_path, monkeypatch, capsys):
    """Issue 12: the estimate timed the start-up (12.6 min printed, 0.1 s taken)."""
    import re

    from fvm.spec import config
    from fvm.material import registry as engines
    from fvm.site import column
    registry = {**engines.available_engines(), "slowstart": SlowStart()}
    for module in (config, column):   # the modules that look engines up
        monkeypatch.setattr(module, "available_engines", lambda: registry)
    cfg = tmp_path / "c.toml"
    # equilibrium within its first check (10 steps), as the P2PSand default's was
    cfg.write_text(CONFIG.format(duration=1.0, schedule="", engine="slowstart", material="",
                                 extra="[equilibrium]\nratio = 0.9")
                   .replace("zones = 10", "zones = 100\nzone_size = [1.0, 1.0, 0.1]"))
    out = run.run(cfg, tmp_path / "out")
    err = capsys.readouterr().err
    estimate = float(re.search(r"x ([0-9.e+-]+) ms/step", err).group(1)) * 1e-3
    n_steps = int(re.search(r"shaking: (\d+) steps of", err).group(1))
    actual = json.loads((out / "timing.json").read_text())["shaking_s"] / n_steps
    assert 1 / 3 < estimate / actual < 3, (estimate, actual)
