# The two commands of a fresh machine (see README):
#   make reproduce   install deltamix and regenerate the paper's figures into results/
#   make test        install deltamix with its test extras and run every test (Rust and Python)
#   make docs        install deltamix with its docs extras and build the documentation (Sphinx,
#                    warnings as errors) into docs/_build/html
# All install into the active virtual environment, or into a project one (.venv) made on
# first use, so that they work where the system Python refuses `pip install` (PEP 668).
VENV ?= .venv
ifdef VIRTUAL_ENV
PYTHON ?= python
else
PYTHON ?= $(VENV)/bin/python
endif

.PHONY: install install-test install-docs reproduce test validation bench docs

$(VENV)/bin/python:
	python3 -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip

install: $(if $(VIRTUAL_ENV),,$(VENV)/bin/python)
	$(PYTHON) -m pip install .

install-test: $(if $(VIRTUAL_ENV),,$(VENV)/bin/python)
	$(PYTHON) -m pip install ".[test]"

install-docs: $(if $(VIRTUAL_ENV),,$(VENV)/bin/python)
	$(PYTHON) -m pip install ".[docs]"

reproduce: install
	$(PYTHON) -m deltamix reproduce --out results

test: install-test
	cargo test --workspace --release
	$(PYTHON) -m pytest -q

validation: install-test
	$(PYTHON) -m pytest -q --run-validation

bench: install
	$(PYTHON) bench/bench_theory.py
	$(PYTHON) bench/bench_sonine.py

docs: install-docs
	$(PYTHON) -m sphinx -W --keep-going -b html docs docs/_build/html
