# beexp: the README's commands. `make setup` is idempotent; every target runs it first.
PYTHON ?= python3
comma  := ,
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup run test bench figures reproduce clean

setup: $(STAMP)

# torch first and pinned: a bare `torch` pulled in later would download a multi-GB CUDA build.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

# A real small experiment: the shipped model and 5 heuristics x 30 paired episodes into runs/,
# then the figures.
RUN_METHODS ?= model,alpha_0.2,alpha_5.0,shannon,nearest_frontier,random_alpha
run: setup
	$(VENV)/bin/beexp eval -m method=$(RUN_METHODS) episodes=30 progress=false \
		hydra/launcher=joblib hydra.launcher.n_jobs=2
	$(VENV)/bin/beexp figures store.root=runs out=analysis

# Tables, figures and report.md of thesis §5 from the result store.
figures: setup
	$(VENV)/bin/beexp figures store.root=runs out=analysis

# The thesis experiment on the default map: train the model (3000 episodes, about 30 min on
# the 2-core CPU: docs/train.md), evaluate it and every heuristic on 500 paired episodes
# (about 5 min), derive the figures. A re-run resumes or skips what is done.
# Every shipped method config (beexp.experiment.config.group_options), read when the recipe runs.
ALL_METHODS = $$($(PY) -c 'from beexp.experiment.config import group_options; print(",".join(group_options("method")))')
reproduce: setup
	$(VENV)/bin/beexp train method=model
	$(VENV)/bin/beexp eval -m method=$(ALL_METHODS) episodes=500 workers=2 progress=false
	$(MAKE) figures

test: setup
	$(VENV)/bin/lint-imports
	$(PY) -m pytest -n 2

bench: setup
	$(PY) benchmarks/bench_env.py
	$(PY) benchmarks/bench_eval.py
	$(PY) benchmarks/bench_agents.py
	$(PY) benchmarks/bench_figures.py

clean:
	rm -rf $(VENV) outputs  # the result store runs/ is kept
