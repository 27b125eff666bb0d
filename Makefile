# visgail: `make figures` reproduces the paper, `make test` runs the tests.
# Both build .venv from requirements.txt when it is missing or older than the file.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export MPLBACKEND := Agg
export PYTHONHASHSEED := 0

.PHONY: venv test figures lab bench clean

# The notebooks, one per paper section, in dependency order. `make -j2 figures` runs
# independent ones side by side; a notebook that needs another's output depends on it.
NOTEBOOKS := 01_environment_rendering
NB_TARGETS := $(NOTEBOOKS:%=nb-%)

venv: $(STAMP)

$(STAMP): requirements.txt
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q torch==2.13.0
	$(VENV)/bin/pip install -q -r requirements.txt
	$(PY) -c "import os, site; open(os.path.join(site.getsitepackages()[0], 'visgail-repo.pth'), 'w').write(os.getcwd() + '\n')"
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest

figures: $(NB_TARGETS)
	@echo "figures/ and results/ refreshed"

nb-%: $(STAMP)
	$(PY) tools/run_notebook.py $*

lab: $(STAMP)
	$(VENV)/bin/jupyter lab notebooks

# Minigrid lives in its own venv (it is only a yardstick for the env benchmark).
MINIGRID_PY := build/venv-minigrid/bin/python
$(MINIGRID_PY): benchmarks/requirements-minigrid.txt
	rm -rf build/venv-minigrid
	$(PYTHON) -m venv build/venv-minigrid
	build/venv-minigrid/bin/pip install -q -r benchmarks/requirements-minigrid.txt

bench: $(STAMP) $(MINIGRID_PY)
	$(PY) benchmarks/bench_env.py

clean:
	rm -rf build
