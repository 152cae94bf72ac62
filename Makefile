# Two entry points (README): `make run` and `make test`. Both bootstrap everything idempotently.
# Overridable: PYTHON (the interpreter the venv is made from; YADE's Python modules are built for
# Debian's python3.11) and YADE_PY (folder of YADE's Python modules, read by rev_yade.dem.yadeenv).
SHELL := /bin/bash
PYTHON ?= /usr/bin/python3.11
VENV := .venv
PY := $(VENV)/bin/python
APT_PACKAGES := yade python3-h5py python3-meshio python3-pytest python3-tqdm python3-matplotlib \
                python3-scipy python3-openpyxl python3-venv python3-pip python3-numba \
                python3-mpi4py openmpi-bin python3-pandas libjemalloc2
PIP_PACKAGES := openseespy
# ruff pinned: what it reports changes between versions (its rules: [tool.ruff] in pyproject.toml)
LINT_PACKAGES := ruff==0.17.7
OUT ?= runs/column
CONFIGS ?= configs/column_default_p2psand.toml configs/column_default_dem.toml
ifdef YADE_PY
export YADE_PY
endif

.PHONY: setup run test test-slow lint bench clean
setup: .stamps/venv

# on the Makefile: a package added to APT_PACKAGES is installed on a machine set up before it
.stamps/apt: Makefile
	@mkdir -p .stamps
	@if ! dpkg -s $(APT_PACKAGES) >/dev/null 2>&1; then \
	  export DEBIAN_FRONTEND=noninteractive; \
	  apt-get update -qq && apt-get install -y -qq --no-install-recommends $(APT_PACKAGES); \
	fi
	@touch $@

# --no-deps: numpy, scipy, h5py, meshio, numba, matplotlib (pyproject's dependencies) come from
# Debian's packages, which pip does not always recognise (h5py); the import check below names a
# missing one.
.stamps/venv: .stamps/apt pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv --system-site-packages $(VENV)
	$(PY) -m pip install -q --no-deps -e .
	$(PY) -c "import numpy, scipy, h5py, meshio, numba, matplotlib, pandas"
	$(PY) -m pip install -q $(PIP_PACKAGES) || echo "warning: pip could not install $(PIP_PACKAGES)"
	@touch $@

run: setup
	OMP_NUM_THREADS=1 $(PY) -m fvm compare $(CONFIGS) --out $(OUT)

test: setup
	OMP_NUM_THREADS=1 $(PY) -m pytest -q -m "not slow"

test-slow: setup
	OMP_NUM_THREADS=1 $(PY) -m pytest -q -m slow

.stamps/lint: .stamps/venv
	$(PY) -m pip install -q $(LINT_PACKAGES)
	@touch $@

lint: .stamps/lint
	$(PY) -m ruff check .

bench: setup
	for b in scripts/benchmarks/bench_*.py; do OMP_NUM_THREADS=1 $(PY) $$b || exit 1; done

clean:
	rm -rf .stamps $(VENV) runs
