# The two commands a user needs: `make repro` (the study) and `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
export PATH := $(abspath $(VENV))/bin:$(PATH)
# Every stage, worker and test process is a new interpreter: with PYTHONDONTWRITEBYTECODE set
# (as on this machine) each one recompiled pandas, scipy and matplotlib from source (bvp_report:
# 11.6 s of CPU against 6.3 s with the bytecode cached). Python writes the cache at first import.
unexport PYTHONDONTWRITEBYTECODE

.PHONY: venv test lint format fmu repro bench screenshots clean

# uv downloads and installs in parallel: ~55 s from an empty cache where pip takes ~150 s
# (measured here; the 300 s repro budget includes this). pip is the fallback. The venv starts
# without pip: ensurepip alone took ~25 s here, and the system pip (>= 22.3, --python) puts uv
# into it in ~5 s; uv then adds pip for the fallback. Meanwhile zig warms its cache for the
# Windows cross build (~70 s of CPU once per zig version, see arm3_fmu.native.cross.stable_zig).
EXTRAS := .[fmu,study,dev]
PIP := $(PY) -m pip install --quiet --disable-pip-version-check
$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv --without-pip $(VENV)
	python3 -m pip --python $(PY) install --quiet --disable-pip-version-check uv \
	  || { $(PY) -m ensurepip --default-pip && $(PIP) uv; } || true
	$(VENV)/bin/uv pip install --quiet --python $(PY) pip 'ziglang>=0.11' 'fmpy>=0.3.20' pefile \
	  || $(PY) -m ensurepip --default-pip
	PYTHONPATH=fmu_src $(PY) -m arm3_fmu.native.warm_zig & warm=$$!; \
	  $(VENV)/bin/uv pip install --quiet --python $(PY) -e '$(EXTRAS)' || $(PIP) -e '$(EXTRAS)'; \
	  status=$$?; wait $$warm; exit $$status
	touch $(STAMP)

venv: $(STAMP)

lint: venv
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

format: venv
	$(VENV)/bin/ruff check --fix .
	$(VENV)/bin/ruff format .

test: venv lint
	$(PY) -m pytest -n 2 --dist loadgroup --durations=15

fmu: venv
	$(PY) -m study.stages.fmu --out-dir data/fmu

# `dvc repro` runs one stage at a time, and most stages use one core. DVC releases its repo lock
# while a stage's command runs and guards each stage's deps and outs with read/write locks, so
# two `dvc repro` processes on disjoint parts of the DAG run side by side (DVC's documented way to
# parallelise; --wait-for-lock makes each wait out the other's bookkeeping). After the shared fmu
# stage, lane A runs the optimal movements and the model files, lane B the rest (measured: both
# end after ~200 s here); the last `dvc repro` runs what needs both (ocp_report, report). Each lane lists its
# stages in order and runs them --single-item: even an up-to-date upstream stage (fmu) takes a
# write lock on its outs when a lane reproduces it, which fails while the other lane reads them
# (tests/study/test_lanes.py checks that the lists are complete, ordered and disjoint).
LANE_A := ocp ocp_muscles viewer_ocp models models_report
LANE_B := bvp bvp_search bvp_report crosscheck crosscheck_report ivp ivp_report grids grids_bvp \
  t_pred grids_report viewer_main
repro: venv
	# DVC deletes a stage's outs before running it, so bad params must stop us before dvc starts.
	python -m study.params params.yaml
	dvc repro fmu
	dvc --wait-for-lock repro --single-item $(LANE_A) & lane_a=$$!; \
	  dvc --wait-for-lock repro --single-item $(LANE_B); lane_b=$$?; \
	  wait $$lane_a; lane_a=$$?; \
	  test $$lane_a -eq 0 -a $$lane_b -eq 0 || { echo "repro: lane A exit $$lane_a, lane B exit $$lane_b" >&2; exit 1; }
	dvc repro

# Lichtblick (../shared/viewer) in headless chromium, the code of tests/study/viewer/test_viewer.py.
screenshots: venv
	$(PY) -m study.viewer.shots --out data/report/viewer --readme docs/viewer.png

bench: venv
	$(PY) tests/bench/bench_library.py

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
