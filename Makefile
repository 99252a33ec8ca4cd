# beexp: the README's commands. `make setup` is idempotent; every target runs it first.
PYTHON ?= python3
comma  := ,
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

# A real small experiment: 5 methods x 30 paired episodes into runs/, then snapshots.
RUN_METHODS ?= alpha_0.2,alpha_5.0,shannon,nearest_frontier,random_alpha
run: setup
	$(VENV)/bin/beexp eval -m method=$(RUN_METHODS) episodes=30 progress=false \
		hydra/launcher=joblib hydra.launcher.n_jobs=2
	$(VENV)/bin/beexp demo --episodes 1 --methods $(subst $(comma), ,$(RUN_METHODS))

test: setup
	$(PY) -m pytest -n 2

bench: setup
	$(PY) benchmarks/bench_env.py
	$(PY) benchmarks/bench_eval.py
	$(PY) benchmarks/bench_agents.py

clean:
	rm -rf $(VENV) outputs  # the result store runs/ is kept
