# visgail: `make figures` reproduces the paper, `make test` runs the tests.
# Both build .venv from requirements.txt when it is missing or older than the file.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export MPLBACKEND := Agg
export PYTHONHASHSEED := 0
# `make figures RAY_ADDRESS=host:port` sends the notebooks' sweeps to a Ray cluster
ifdef RAY_ADDRESS
export VISGAIL_RAY_ADDRESS := $(RAY_ADDRESS)
endif
# `make figures BUDGET=paper` runs the notebooks at the paper's sizes (visgail.budgets) into
# figures/paper/, results/paper/, runs/paper/ and the report paper/REPRODUCTION_paper_budget.md
BUDGET ?= cpu
ifeq ($(filter $(BUDGET),cpu paper),)
$(error unknown BUDGET '$(BUDGET)': choose one of cpu, paper)
endif
REPORT_ARGS_cpu :=
REPORT_ARGS_paper := --results results/paper --figures figures/paper --out paper/REPRODUCTION_paper_budget.md

.PHONY: venv test lint format strip figures notebooks report lab bench clean

# The notebooks, one per paper section, in dependency order. `make -j2 figures` runs
# independent ones side by side; a notebook that needs another's output depends on it.
# 06 and 07 (beyond the paper) come first: they are the longest, and each runs its seeds on
# two worker processes, while the paper's notebooks take turns in a slot as one frees.
NOTEBOOKS := 06_beyond_the_dagger_problem 07_adversarial_imitation_at_scale 08_all_games_from_pixels_and_text \
	01_environment_rendering \
	02_manyhot_baseline 03_image_model_training 04_generalization_quiver 05_step_count_comparison
NB_TARGETS := $(NOTEBOOKS:%=nb-%)

venv: $(STAMP)

$(STAMP): requirements.txt
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q torch==2.13.0
	$(VENV)/bin/pip install -q -r requirements.txt
	$(VENV)/bin/pip install -q --no-deps --no-build-isolation -e .
	touch $(STAMP)

# The tests on TEST_WORKERS processes (pytest-xdist), each test file on one of them (its
# module fixtures, such as a notebook's quick run, then run once); the slowest files start
# first (tests/conftest.py). `make test TEST_WORKERS=1` runs them in this process.
TEST_WORKERS ?= 2
test: $(STAMP) lint
	$(PY) -m pytest $(if $(filter 1,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile)

# ruff's lint rules and formatting (configured in pyproject.toml) on the whole tree
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

format: $(STAMP)
	$(VENV)/bin/ruff check --fix .
	$(VENV)/bin/ruff format .

# After editing notebooks (in JupyterLab, or their .py twins elsewhere): bring each pair in
# sync (jupytext updates the older file from the newer), then strip outputs and papermill
# records from the .ipynb (the twins hold no outputs). In this order, so no edit is lost.
strip: $(STAMP)
	$(VENV)/bin/jupytext --sync notebooks/*.ipynb
	$(VENV)/bin/nbstripout --keep-id --extra-keys "metadata.papermill cell.metadata.papermill cell.metadata.execution" notebooks/*.ipynb

# Two notebooks at a time (each runs torch on one thread), then the report.
figures: $(STAMP)
	@start=$$(date +%s); $(MAKE) --no-print-directory -j2 notebooks && $(MAKE) --no-print-directory report; \
	echo "make figures: $$(( $$(date +%s) - start )) s wall"

notebooks: $(NB_TARGETS)

report: $(STAMP)
	$(PY) tools/make_report.py $(REPORT_ARGS_$(BUDGET))

nb-%: $(STAMP)
	$(PY) tools/run_notebook.py $* --budget $(BUDGET)

# notebook 05 evaluates the models that notebook 04 trains
nb-05_step_count_comparison: nb-04_generalization_quiver

# JupyterLab on notebooks/ (as root too); without a display it prints the URL with its token
lab: $(STAMP)
	$(PY) tools/lab.py

# Minigrid lives in its own venv (it is only a yardstick for the env benchmark).
MINIGRID_PY := build/venv-minigrid/bin/python
$(MINIGRID_PY): benchmarks/requirements-minigrid.txt
	rm -rf build/venv-minigrid
	$(PYTHON) -m venv build/venv-minigrid
	build/venv-minigrid/bin/pip install -q -r benchmarks/requirements-minigrid.txt

bench: $(STAMP) $(MINIGRID_PY)
	$(PY) benchmarks/bench_env.py
	$(PY) benchmarks/bench_train.py

clean:
	rm -rf build
