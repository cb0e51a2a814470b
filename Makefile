# o3dcage: `make demo` and `make test` work on a fresh machine (they set up .venv first).
SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.o3dcage-installed
DEMO_DIR ?= demo_output
BENCH_DIR ?= bench_output

.PHONY: demo test bench setup clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	@bash scripts/ensure_system_deps.sh
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	@# exactly this spelling: it takes the CPU build on disk instead of a multi-GB CUDA build
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[dev]"
	@touch $(STAMP)

#: the built-in character's left elbow (x points to the character's left); the joint nearest to it is bent
LEFT_ELBOW := [0.474,1.469,0]

demo: $(STAMP)
	$(VENV)/bin/o3dcage output.dir=$(DEMO_DIR)
	$(VENV)/bin/o3dcage-bend cage=$(DEMO_DIR)/cage.obj 'joint=$(LEFT_ELBOW)' angle=60 output.dir=$(DEMO_DIR)/bend_left_elbow
	$(PY) scripts/check_demo_bend.py $(DEMO_DIR)/bend_left_elbow --angle 60
	@echo "cage and report written to $(DEMO_DIR)/, the character with its left elbow bent by 60° to $(DEMO_DIR)/bend_left_elbow/"

test: $(STAMP)
	@# two workers: the suite's pipeline runs are CPU-bound and independent
	$(PY) -m pytest -q -n 2

bench: $(STAMP)
	@# writes $(BENCH_DIR)/results.*, regenerates docs/benchmarks.md and adds a run to benchmarks/history/
	$(VENV)/bin/o3dcage-bench output.dir=$(BENCH_DIR) jobs=2 docs=docs/benchmarks.md history=benchmarks/history

clean:
	rm -rf $(VENV) $(DEMO_DIR) $(BENCH_DIR) build dist *.egg-info
