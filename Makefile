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

venv: $(STAMP)

$(STAMP): requirements.txt
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q torch==2.13.0
	$(VENV)/bin/pip install -q -r requirements.txt
	$(PY) -c "import os, site; open(os.path.join(site.getsitepackages()[0], 'visgail-repo.pth'), 'w').write(os.getcwd() + '\n')"
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest

figures: $(STAMP)
	$(PY) -m visgail.reproduce

lab: $(STAMP)
	$(VENV)/bin/jupyter lab notebooks

bench: $(STAMP)
	$(PY) benchmarks/bench_env.py

clean:
	rm -rf build
