# The two quick-start commands: `make run` (default scenario, writes results/default/) and
# `make test` (the whole test suite). Both create the virtual environment on first use.
# `make test-fast`: the unit tier only (no closed-loop `sim`, no `slow` tests), under a minute.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: run test test-fast bench lint

$(STAMP): pyproject.toml requirements.lock scripts/ensure-system-deps.sh
	scripts/ensure-system-deps.sh
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.lock
	$(PY) -m pip install -q --disable-pip-version-check --no-deps -e .
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/agorp run --out results/default --overwrite

test: $(STAMP)
	$(PY) -m pytest -q

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow and not sim"

bench: $(STAMP)
	$(PY) bench/bench_run.py

lint: $(STAMP)
	$(VENV)/bin/ruff check . && $(VENV)/bin/ruff format --check .
