# Two commands do all set-up on a fresh machine: `make run` and `make test`.
# Both bootstrap .venv (Python 3.11, pinned versions from pyproject.toml) first.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
EXTRAS ?= test,report,oracle,sweep,bench

.PHONY: run test test-all bench venv clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip==25.3
	$(PY) -m pip install --quiet -e ".[$(EXTRAS)]"
	touch $(STAMP)

run: $(STAMP)
	$(PY) -m robotadapt.cli run thesis --out out/thesis

# The fast core (what CI runs); slow cases are marked `slow`.
test: $(STAMP)
	$(PY) -m pytest -m "not slow" -q

test-all: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) -m benchmarks.run

clean:
	rm -rf $(VENV) out build *.egg-info src/*.egg-info
