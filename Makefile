# The quick start: `make throw` runs one throw, `make test` runs the tests.
# Each creates .venv and installs the project on first use.
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.installed-stamp

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -e '.[test]'
	touch $(STAMP)

.PHONY: setup throw test lint benchmark
setup: $(STAMP)

throw: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/python -m diagrams.throw $(ARGS)

# The suite on two workers (pytest-xdist), one test file per unit of work (tests/conftest.py):
# two, not -n auto, because this machine has two cores and the suite is measured there; on a
# bigger one, `make test TEST_WORKERS=4`.
TEST_WORKERS ?= 2
test: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/python -m pytest -n $(TEST_WORKERS) --dist loadgroup --no-loadscope-reorder

lint: $(STAMP)
	$(VENV)/bin/ruff check .

benchmark: $(STAMP)
	$(VENV)/bin/python -m analysis.benchmark
