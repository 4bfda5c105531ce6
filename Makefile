# Two entry points for a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
# pytest-xdist processes: one per logical core (`make test TEST_WORKERS=0` runs in-process).
TEST_WORKERS ?= logical
BIN := $(VENV)/bin

.PHONY: demo test test-fast lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

# A stamp per extras set, so the install reruns when pyproject.toml changes.
$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e '.[test,dev]'
	touch $@ $(VENV)/.installed

demo: $(VENV)/.installed
	$(BIN)/probe demo --out runs/demo

test: $(VENV)/.installed-test
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist worksteal

# The same without the tests marked slow (20 s or more each).
test-fast: $(VENV)/.installed-test
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist worksteal -m "not slow"

bench: $(VENV)/.installed-test
	$(BIN)/python scripts/bench_planner.py
	$(BIN)/python scripts/bench_sim.py
	$(BIN)/python scripts/bench_spatial.py
	$(BIN)/python scripts/plan_meshes.py
	$(BIN)/python scripts/bench_envs.py --out runs/bench/envs.json
	$(BIN)/python scripts/thesis_claims.py

clean:
	rm -rf $(VENV) runs .pytest_cache
