# Two commands set up and run everything on a fresh machine (Python 3.11, make, gcc):
#   make demo   -- create .venv if missing, install, run the closed-loop demo
#   make test   -- create .venv if missing, install, run ruff, mypy and the test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test lint typecheck pytest bench clean

$(STAMP): requirements.txt setup.py package.xml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt
	# compat mode: a plain .pth to the source tree (setuptools' meta-path finder warns about
	# same-named folders at every install, and finds nothing more for this flat layout)
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation \
		--config-settings editable_mode=compat -e .
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/imu-ipp demo --out demo_out

lint: $(STAMP)
	$(BIN)/ruff check imu_ipp_ros test bench
	$(BIN)/ruff format --check imu_ipp_ros test bench

typecheck: $(STAMP)
	$(BIN)/mypy imu_ipp_ros

# pytest exits 5 when it collected nothing: that is a failure here, and make propagates it.
pytest: $(STAMP)
	$(BIN)/python -m pytest

test: lint typecheck pytest

bench: $(STAMP)
	@for b in bench/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) build install log demo_out .pytest_cache .mypy_cache .ruff_cache *.egg-info
	find imu_ipp_ros -name '*.nbi' -delete -o -name '*.nbc' -delete  # numba's compiled kernels
