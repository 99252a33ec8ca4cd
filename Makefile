# beexp: the README's commands. `make setup` is idempotent; every target runs it first.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup run test bench clean

setup: $(STAMP)

# torch first and pinned: a bare `torch` pulled in later would download a multi-GB CUDA build.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

run: setup
	$(VENV)/bin/beexp demo --episodes 10

test: setup
	$(PY) -m pytest -n 2

bench: setup
	$(PY) benchmarks/bench_env.py

clean:
	rm -rf $(VENV) runs analysis/out
