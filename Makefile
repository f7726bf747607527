# The two commands a new user needs:  `make demo`  and  `make test`.
# Each creates .venv and installs prsr (with constraints.txt) when needed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-fast lint docs bench clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e ".[dev]"
	$(BIN)/python -m prsr.inference._warmup
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/prsr demo

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

test-fast: $(STAMP)
	$(BIN)/python -m pytest -m "not slow"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

docs: $(STAMP)
	$(BIN)/mkdocs build --strict

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_exact.py
	$(BIN)/python benchmarks/bench_mcmc.py
	$(BIN)/python benchmarks/bench_sim.py

clean:
	rm -rf $(VENV) site build *.egg-info
