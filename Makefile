# Two commands do all set-up on a fresh machine: `make run` and `make test`.
# Both bootstrap .venv (Python 3.11) from requirements.lock, the exact versions CI tests;
# pyproject.toml states the compatible ranges a user's environment may bring instead.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
EXTRAS ?= test,report,oracle,sweep,bench

.PHONY: run test test-all bench venv lock clean

venv: $(STAMP)

$(STAMP): pyproject.toml requirements.lock
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip==25.3
	$(PY) -m pip install --quiet --no-deps -r requirements.lock
	$(PY) -m pip install --quiet --no-deps -e .
	touch $(STAMP)

# The lock lists every package (dependencies of dependencies too), so it is installed with
# --no-deps: nothing outside it is resolved (yourdfpy asks for trimesh[easy]; robotadapt needs
# only trimesh itself, and the tests show it).
# Re-resolve the ranges of pyproject.toml (with every extra) in a scratch environment and write
# the exact versions to requirements.lock; run the full suite before committing a new lock.
lock:
	rm -rf build/lock-venv && $(PYTHON) -m venv build/lock-venv
	build/lock-venv/bin/python -m pip install --quiet --upgrade pip==25.3
	build/lock-venv/bin/python -m pip install --quiet ".[$(EXTRAS)]"
	{ echo "# Exact versions installed by make (regenerate with make lock)."; \
	  build/lock-venv/bin/python -m pip freeze --exclude robotadapt; } > requirements.lock
	rm -rf build/lock-venv

run: $(STAMP)
	$(PY) -m robotadapt.cli run thesis --out out/thesis

# The fast core (what CI runs); slow cases are marked `slow`. One worker per core (pytest-xdist),
# a test file per worker: the suite is dominated by single-threaded XLA compiles (cold cache:
# 413 s on 2 workers against 717 s in one process, on the 2-core machine).
test: $(STAMP)
	$(PY) -m pytest -m "not slow" -q -n auto --dist loadfile

test-all: $(STAMP)
	$(PY) -m pytest -q -n auto --dist loadfile

bench: $(STAMP)
	$(PY) -m benchmarks.run

clean:
	rm -rf $(VENV) out build *.egg-info src/*.egg-info
