# The two commands a new user needs:  `make demo`  and  `make test`.
# Each creates .venv and installs prsr (with constraints.txt) when needed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-fast lint docs bench reproduction clean clean-cache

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

# Every table and figure of docs/learning.md and docs/reproduction.md, from scratch (seed 0):
# about 25 minutes on 2 cores.  `prsr evaluate --small` is the reduced run (under 2 minutes).
LEARN := --data paper200 --evaluate --num-sets 1 --test-sets 5 --quiet
reproduction: $(STAMP)
	test -f paper200/manifest.json || $(BIN)/prsr simulate --scenes 200 --seed 0 --out paper200 --workers 2
	$(BIN)/prsr train $(LEARN) --models svm,svm-libsvm,hist-gradient-boosting --protocol both \
		--report docs/figures/learning
	$(BIN)/prsr train $(LEARN) --models svm,svm-libsvm,hist-gradient-boosting --protocol both \
		--not-supp-ratio 2 --report docs/figures/learning/paper-mix
	$(BIN)/prsr train $(LEARN) --pairs all --models hist-gradient-boosting \
		--report docs/figures/learning/all-pairs
	$(BIN)/prsr evaluate --classifier train --protocol both --out prsr-evaluation --quiet
	mkdir -p prsr-evaluation-default && cp -r prsr-evaluation/cache prsr-evaluation-default/
	$(BIN)/prsr evaluate --classifier default --protocol both --out prsr-evaluation-default --quiet
	cp prsr-evaluation/figures/*.png docs/figures/

clean:
	rm -rf $(VENV) site build *.egg-info

# numba checks a cached function against its own file only: after editing a kernel that
# another file's kernels call (_mcmc_kernels.py, from _tempering.py), drop the cache.
clean-cache:
	find prsr -name '*.nbi' -delete -o -name '*.nbc' -delete
