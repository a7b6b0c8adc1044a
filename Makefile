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

test: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/python -m pytest

lint: $(STAMP)
	$(VENV)/bin/ruff check .

benchmark: $(STAMP)
	$(VENV)/bin/python -m analysis.benchmark
