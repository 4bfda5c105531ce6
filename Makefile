# Two entry points for a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV ?= .venv
# Tested versions of every dependency: installs reproduce (`make lock` refreshes the file;
# `make test-latest` runs the suite against the newest releases in a venv of its own).
CONSTRAINTS ?= requirements/lock.txt
# pytest-xdist processes: one per logical core (`make test TEST_WORKERS=0` runs in-process).
TEST_WORKERS ?= logical
BIN := $(VENV)/bin
PIP_CONSTRAINTS := $(if $(CONSTRAINTS),-c $(CONSTRAINTS))

.PHONY: demo test test-fast test-latest lint bench lock clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

# A stamp per extras set, so the install reruns when pyproject.toml or the lock changes.
$(VENV)/.installed: pyproject.toml $(CONSTRAINTS) | $(BIN)/python
	$(BIN)/pip install --quiet $(PIP_CONSTRAINTS) -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml $(CONSTRAINTS) | $(BIN)/python
	$(BIN)/pip install --quiet $(PIP_CONSTRAINTS) -e '.[test,dev]'
	touch $@ $(VENV)/.installed

demo: $(VENV)/.installed
	$(BIN)/probe demo --out runs/demo
	@echo "Run the command line as $(BIN)/probe (or 'source $(BIN)/activate', then 'probe --help')."

test: $(VENV)/.installed-test
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist worksteal

# The same without the tests marked slow (20 s or more each).
test-fast: $(VENV)/.installed-test
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist worksteal -m "not slow"

# The suite against today's newest releases, unconstrained, in a venv of its own.
test-latest:
	$(MAKE) test VENV=.venv-latest CONSTRAINTS=

# Re-resolve the newest releases in a scratch venv and record them as the tested set.
lock:
	rm -rf .venv-lock
	$(PYTHON) -m venv .venv-lock
	.venv-lock/bin/pip install --quiet --upgrade pip
	.venv-lock/bin/pip install --quiet -e '.[test,dev]'
	@mkdir -p requirements
	( echo "# Tested versions (make lock); make demo, make test and CI install with pip -c this file."; \
	  .venv-lock/bin/pip freeze --exclude-editable | grep -v '^pip==' ) > $(CONSTRAINTS)
	rm -rf .venv-lock

bench: $(VENV)/.installed-test
	$(BIN)/python scripts/bench_planner.py
	$(BIN)/python scripts/bench_sim.py
	$(BIN)/python scripts/bench_spatial.py
	$(BIN)/python scripts/bench_locate.py
	$(BIN)/python scripts/plan_meshes.py
	$(BIN)/python scripts/bench_envs.py --out runs/bench/envs.json
	$(BIN)/python scripts/thesis_claims.py

clean:
	rm -rf $(VENV) .venv-latest runs .pytest_cache
