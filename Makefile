# The two commands of a fresh machine (see README):
#   make reproduce   install deltamix and regenerate the paper's figures into results/
#   make test        install deltamix with its test extras and run every test (Rust and Python)
PYTHON ?= python3

.PHONY: install install-test reproduce test validation bench

install:
	$(PYTHON) -m pip install .

install-test:
	$(PYTHON) -m pip install ".[test]"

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
