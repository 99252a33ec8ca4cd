# beexp: the README's commands. `make setup` is idempotent; every target runs it first.
PYTHON ?= python3
comma  := ,
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup run test soak bench figures reproduce generalisation frontier-policy seed-study clean

setup: $(STAMP)

# torch first and pinned: a bare `torch` pulled in later would download a multi-GB CUDA build.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

# A real small experiment: the shipped thesis model, the shipped frontier-choosing model and 5
# heuristics x 30 paired episodes into runs/,
# then the figures.
RUN_METHODS ?= model,model_frontier,alpha_0.2,alpha_5.0,shannon,nearest_frontier,random_alpha
run: setup
	$(VENV)/bin/beexp eval -m method=$(RUN_METHODS) episodes=30 progress=false \
		hydra/launcher=joblib hydra.launcher.n_jobs=2
	$(VENV)/bin/beexp figures store.root=runs out=analysis

# Tables, figures and report.md of thesis §5 from the result store.
figures: setup
	$(VENV)/bin/beexp figures store.root=runs out=analysis

# The thesis experiment on the default map: train the model (3000 episodes: 37 min on a 2-core
# CPU with native bf16, ~46 min estimated in fp32 on one without: docs/train.md, benchmarks.md),
# evaluate it and every heuristic on 500 paired episodes
# (about 5 min), derive the figures. A re-run resumes or skips what is done.
# Every shipped method config (beexp.experiment.config.group_options), read when the recipe runs.
ALL_METHODS = $$($(PY) -c 'from beexp.experiment.config import group_options; print(",".join(group_options("method")))')
reproduce: setup
	$(VENV)/bin/beexp train method=model
	$(VENV)/bin/beexp eval -m method=$(ALL_METHODS) episodes=500 workers=2 progress=false
	$(MAKE) figures

# docs/generalisation.md: every shipped policy against the fixed α, nearest frontier
# and random α, paired over the same episodes, into runs-generalisation/, and a report per env.
# (a)+(b) the fixed map and unseen generated offices and classrooms, 500 episodes: the thesis
# model and model_mixed trained from every start (one seed each, models/*_allstarts.pt), the
# layout-trained one (one seed under simulation version 2, models/model_office_sim2.pt), the
# five-α action set and the window-design models (offices for 3000 and 1500 episodes; offices
# and classrooms).
# (c) the shipped maps of other sizes (the 12 m x 9 m sample office, the 30 m x 30 m generated
# floor, the real TurtleBot3 arena, MRPT's real hall; ENV:EPISODES, the floor's episodes are
# ~15x longer): only the window design reads them.
GEN_ENVS ?= default office_random classroom
GEN_MAP_ENVS ?= ros_sample:500 ros_floor:100 ros_tb3:500 ros_hall:500
GEN_METHODS ?= alpha_0.2,alpha_0.5,alpha_1.0,alpha_2.0,alpha_5.0,nearest_frontier,random_alpha
GEN_STORE ?= runs-generalisation
# -m first (Hydra's flags precede the overrides); a one-value sweep is one job
GEN_EVAL = $(VENV)/bin/beexp eval -m workers=2 progress=false store.root=$(GEN_STORE)
GEN_WINDOW = method=model env.observation=window checkpoint=models/model_window.pt
GEN_LAYOUTS = method=model env.observation=window checkpoint=models/model_window_layouts.pt
GEN_WINDOW_1500 = method=model env.observation=window checkpoint=models/model_window_1500.pt
generalisation: setup
	for env in $(GEN_ENVS); do \
	  $(GEN_EVAL) method=$(GEN_METHODS) env=$$env episodes=500 && \
	  $(GEN_EVAL) method=model_five env=$$env episodes=500 && \
	  $(GEN_EVAL) method=model checkpoint=models/model_allstarts.pt env=$$env episodes=500 && \
	  $(GEN_EVAL) method=model_mixed checkpoint=models/model_mixed_allstarts.pt env=$$env episodes=500 && \
	  $(GEN_EVAL) method=model checkpoint=models/model_office_sim2.pt env=$$env episodes=500 && \
	  $(GEN_EVAL) $(GEN_WINDOW) env=$$env episodes=500 && \
	  $(GEN_EVAL) $(GEN_LAYOUTS) env=$$env episodes=500 && \
	  $(GEN_EVAL) $(GEN_WINDOW_1500) env=$$env episodes=500 || exit 1; \
	done
	for pair in $(GEN_MAP_ENVS); do \
	  env=$${pair%%:*}; n=$${pair##*:}; \
	  $(GEN_EVAL) method=$(GEN_METHODS) env=$$env episodes=$$n && \
	  $(GEN_EVAL) $(GEN_WINDOW) env=$$env episodes=$$n && \
	  $(GEN_EVAL) $(GEN_LAYOUTS) env=$$env episodes=$$n && \
	  $(GEN_EVAL) $(GEN_WINDOW_1500) env=$$env episodes=$$n || exit 1; \
	done
	for env in $(GEN_ENVS) $(foreach p,$(GEN_MAP_ENVS),$(firstword $(subst :, ,$(p)))); do \
	  $(VENV)/bin/beexp figures store.root=$(GEN_STORE) env_label=$$env reference=alpha_0.2 \
	    'paired.metrics=[steps,path_m,t95]' snapshot.enabled=false \
	    out=analysis-generalisation/$$env || exit 1; \
	done

# docs/frontier-policy.md: model_frontier trained with seeds 0-2 (rollout learner, ~25 min each,
# two at a time), every seed's best.pt and the baselines on paired episodes of the fixed office,
# unseen generated offices and classrooms and the shipped real maps, into runs-frontier/, and
# the verdict over the seeds. A re-run resumes or skips what is done.
FP_SEEDS ?= 0,1,2
frontier-policy: setup
	$(PY) scripts/frontier_policy.py --seeds $(FP_SEEDS) --store runs-frontier

# docs/results.md: the thesis learner (and model_mixed) trained with seeds 0-4 on the fixed
# office's training starts (3000 episodes, ~50-80 min each on 2 cores, two at a time), every
# seed's best and final network and every heuristic on 500 held-out starts, into runs-seeds/;
# then the committed episodes and the doc's tables. A re-run resumes or skips what is done.
SEEDS ?= 0,1,2,3,4
seed-study: setup
	$(PY) scripts/seed_study.py run --seeds $(SEEDS) --store runs-seeds
	$(PY) scripts/seed_study.py export --store runs-seeds
	$(PY) scripts/seed_study.py tables

test: setup
	$(VENV)/bin/lint-imports
	$(PY) -m pytest -n 2

# Every heuristic on 2,000+ episodes over generated maps at 0.1-0.025 m and every shipped map:
# every decision makes progress, every truncated episode is explained (docs/testing.md).
soak: setup
	$(PY) -m beexp.experiment.soak --workers 2 --out soak-report.md

bench: setup
	$(PY) benchmarks/bench_env.py
	$(PY) benchmarks/bench_setup.py
	$(PY) benchmarks/bench_native.py
	$(PY) benchmarks/bench_observation.py
	$(PY) benchmarks/bench_eval.py
	$(PY) benchmarks/bench_agents.py
	$(PY) benchmarks/bench_frontier_policy.py
	$(PY) benchmarks/bench_figures.py

clean:
	rm -rf $(VENV) outputs  # the result store runs/ is kept
