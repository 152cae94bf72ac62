"""Set-up: the interpreter and YADE's path are overridable, the Python dependencies declared (issue 12)."""
import os
import subprocess
import sys
import tomllib
from pathlib import Path

from conftest import REPO


def test_yade_path_comes_from_the_environment(tmp_path):
    env = {**os.environ, "YADE_PY": str(tmp_path / "elsewhere")}
    code = "from rev_yade.dem import yadeenv; print(yadeenv.YADE_PY); yadeenv.load()"
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=REPO)
    assert proc.stdout.strip() == str(tmp_path / "elsewhere")
    assert proc.returncode != 0 and "set YADE_PY" in proc.stderr   # a clear error, not a bare ImportError


def test_makefile_takes_the_interpreter_from_PYTHON():
    out = subprocess.run(["make", "-n", "-B", ".stamps/venv", "PYTHON=/opt/other/python3"], cwd=REPO,
                         capture_output=True, text=True, check=True).stdout
    assert "/opt/other/python3 -m venv --system-site-packages" in out
    assert "/usr/bin/python3.11" not in out


def test_pyproject_declares_the_dependencies_and_extras():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    names = {d.split(">")[0].split("=")[0].strip() for d in project["dependencies"]}
    assert {"numpy", "scipy", "h5py", "meshio", "numba", "matplotlib"} <= names
    extras = project["optional-dependencies"]
    assert "mpi4py" in " ".join(extras["mpi"]) and "openseespy" in " ".join(extras["peers"])


def test_ci_lints_with_the_projects_ruff_config_before_the_tests():
    config = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert {"E", "F"} <= set(config["tool"]["ruff"]["lint"]["select"])
    steps = [line.strip() for line in (REPO / ".ci/run").read_text().splitlines() if line.startswith("make")]
    assert steps == ["make lint", "make test"]


def test_ci_and_every_test_session_start_from_an_empty_packing_cache():
    """Issue 22: a new user has no packing cache; CI points GEOMS_CACHE at a new empty folder and
    the suite's conftest gives every session one of its own (this one's is empty of foreign files)."""
    ci = (REPO / ".ci/run").read_text()
    assert "GEOMS_CACHE=$(mktemp -d)" in ci and "export GEOMS_CACHE" in ci
    cache = Path(os.environ["GEOMS_CACHE"])
    assert cache.name.startswith("geoms-test-cache-") or os.environ.get("GEOMS_TEST_CACHE")
