# kgad — make help lists the targets.
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
STAMP := $(VENV)/.installed
TRACKING_URI ?= sqlite:///mlflow.db

.DEFAULT_GOAL := help
.PHONY: help install run test test-fast test-full lint typecheck ui server postgres bench bench-sweep reproduce-tables archive extract extract-seeds clean

help:  ## list the targets
	@grep -E '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*?## "}; {printf "  make %-10s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	# torch first, pinned: the CPU wheel on local disk (any other resolution pulls a multi-GB CUDA build)
	$(PIP) install --quiet torch==2.13.0
	$(PIP) install --quiet -e '.[dev,cluster]'
	touch $(STAMP)

install: $(STAMP)  ## create .venv and install kgad with its test tools and cluster launchers (torch==2.13.0 first)

run: $(STAMP)  ## set up, then run the default cell (egg, ppo, length, kg_prior=on, budget=quick); overrides in ARGS="task=gear kg_prior=off"
	$(PY) -m kgad.run $(ARGS)

test: $(STAMP)  ## set up, then run the whole test suite (what CI runs): two workers, then the serial tests alone
	$(PY) -m pytest -q -m "not full and not serial" -n 2 --dist loadfile --durations=15
	$(PY) -m pytest -q -m "serial and not full" --durations=10

test-fast: $(STAMP)  ## the fast tests only (no slow end-to-end cells)
	$(PY) -m pytest -q -m "not slow and not full"

test-full: lint typecheck $(STAMP)  ## lint, type-check and the whole suite (with the `full` tests)
	$(PY) -m pytest -q -m "not serial" -n 2 --dist loadfile --durations=15
	$(PY) -m pytest -q -m serial --durations=10

lint: $(STAMP)  ## ruff (fix with: .venv/bin/ruff check --fix kgad tests)
	$(VENV)/bin/ruff check kgad tests

typecheck: $(STAMP)  ## mypy over the package
	$(VENV)/bin/mypy kgad

ui: $(STAMP)  ## MLflow UI on http://127.0.0.1:5000 over the project's tracking store
	$(VENV)/bin/mlflow ui --host 127.0.0.1 --port 5000 --backend-store-uri $(TRACKING_URI)

server: $(STAMP) postgres  ## MLflow tracking server on PostgreSQL at http://127.0.0.1:5000 for several writers (cells: tracking=server)
	$(PY) -m kgad.tracking.server --dir .kgad-server

postgres:  ## install PostgreSQL's server programs if missing (Debian package; the tracking server's store)
	@if ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1 || command -v initdb >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >/dev/null; \
	else sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >/dev/null; fi

bench: $(STAMP)  ## where a cell's time goes; env.step overhead; PPO against Stable-Baselines3; each learner's speed
	$(PY) -m kgad.tools.bench.cell
	# Stable-Baselines3 only as the benchmark's reference, --no-deps so the torch pin holds
	$(PIP) install --quiet --no-deps 'stable-baselines3==2.9.2'
	$(PY) -m kgad.tools.bench.learners

bench-sweep: $(STAMP)  ## a smoke sweep's cells per hour under joblib (2 workers) vs one cell at a time (kgad.tools.bench.sweep)
	$(PY) -m kgad.tools.bench.sweep --cells 4 --jobs 2 --rounds 2

RESULTS := docs/results.md
TABLES := ppo_tasks mechanisms ppo_lr ppo_search ppo_baseline skill_arms skill_learners skill_actor_bound skill_short_prior skill_anneal_lr
CURVES := skill_arms skill_learners skill_actor_bound skill_short_prior skill_anneal_lr
# runs of another experiment that a table shows beside its own (kgad.reports.tables --also): PPO's
# skill_arms cells at skill_learners' task and budget, not run twice
ALSO_skill_learners := --also skill_arms
# the constant-rate egg cells beside the annealed ones
ALSO_skill_anneal_lr := --also skill_arms

reproduce-tables: $(STAMP)  ## import the archived runs (experiments/runs/*.jsonl) into $(TRACKING_URI), then rewrite the tables of docs/results.md from its runs (kgad.reports.tables)
	if ls experiments/runs/*.jsonl >/dev/null 2>&1; then $(PY) -m kgad.tracking.archive import experiments/runs/*.jsonl --tracking-uri $(TRACKING_URI); fi
	$(foreach e,$(TABLES),$(PY) -m kgad.reports.tables --tracking-uri $(TRACKING_URI) --experiment $(e) $(ALSO_$(e)) --readme $(RESULTS) --figure experiments/figures/$(e).png --missing-ok &&) true
	$(foreach e,$(CURVES),$(PY) -m kgad.reports.curves --tracking-uri $(TRACKING_URI) --experiment $(e) $(ALSO_$(e)) --readme $(RESULTS) --figure experiments/figures/$(e)_curves.png --missing-ok &&) true

ppo-baseline: $(STAMP)  ## plain PPO on the cube at the best setting of experiment=ppo_search (read from its runs in $(TRACKING_URI)), 3 seeds x budget=paper,long
	$(PY) -m kgad.run experiment=ppo_baseline tracking.uri=$(TRACKING_URI) $$($(PY) -m kgad.reports.tables --tracking-uri $(TRACKING_URI) --experiment ppo_search --best)

extract: $(STAMP)  ## knowledge extraction: write the corpus's split files, train the entity and relation models (ours and the baselines), evaluate them on the test split into docs/extraction.md
	$(PY) -m kgad.extract corpus
	$(PY) -m kgad.extract train
	$(PY) -m kgad.extract evaluate --table docs/extraction.md

extract-seeds: $(STAMP)  ## the entity tagger and both relation models trained on 3 seeds (the defaults: each one's median seed by dev F1), then evaluated with the seeds' spread into docs/extraction.md
	$(PY) -m kgad.extract corpus
	$(PY) -m kgad.extract train --seeds 0,1,2 --only bert_crf,bilstm_att,bert_onepass
	$(PY) -m kgad.extract evaluate --table docs/extraction.md

archive: $(STAMP)  ## write the runs of the experiments of docs/results.md in $(TRACKING_URI) to experiments/runs/<experiment>.jsonl (kgad.tracking.archive; commit them)
	for e in $(TABLES); do $(PY) -m kgad.tracking.archive export --tracking-uri $(TRACKING_URI) --experiment $$e --missing-ok || exit 1; done

clean:  ## remove run outputs (keeps .venv and mlflow.db)
	rm -rf outputs multirun .pytest_cache .ruff_cache .mypy_cache
