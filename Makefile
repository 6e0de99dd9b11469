# sarl — every target builds the hash-checked virtual environment first, so a fresh machine needs only
# Python 3.11 and make.  Verbs are phony; chapter outputs are real files (see `report/`).
SHELL := bash
.SHELLFLAGS := -eu -o pipefail -c
.DELETE_ON_ERROR:
.DEFAULT_GOAL := help

PYTHON  ?= python3.11
VENV    := .venv
PY      := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
PROFILE ?= full
export PYTHONHASHSEED := 0
# One BLAS thread per process: small-matrix algebra is several times slower with two on 2 cores.
export OMP_NUM_THREADS := 1
export OPENBLAS_NUM_THREADS := 1
export MKL_NUM_THREADS := 1
export MPLBACKEND := Agg

LIB_SOURCES := $(wildcard sarl_lib/*.py) pyproject.toml environment.lock

.PHONY: help venv test reproduce bench lab lock clean

help:
	@echo "make reproduce [PROFILE=quick|full]  rebuild every table and figure into report/"
	@echo "make test                           run the test suite (library, notebooks, browser)"
	@echo "make bench                          print name: value benchmark lines"
	@echo "make lab                            JupyterLab with the rating notebook"
	@echo "make lock                           recompile environment.lock from requirements.in"

venv: $(STAMP)
$(STAMP): environment.lock pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found; sarl needs CPython 3.11 (pybullet has wheels up to 3.11)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check --require-hashes --no-deps -r environment.lock
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	$(PY) -m ipykernel install --sys-prefix --name python3 --display-name "Python 3 (sarl)" >/dev/null
	touch $@

lock: $(STAMP)
	$(VENV)/bin/uv pip compile --quiet --generate-hashes --python-version 3.11.7 \
	    --python-platform x86_64-manylinux_2_28 requirements.in -o environment.lock

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) -m benchmarks

clean:
	rm -rf report .cache

include mk/reproduce.mk
include mk/lab.mk
include mk/chapters345.mk
