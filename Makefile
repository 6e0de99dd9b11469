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

LIB_SOURCES := $(wildcard sarl_lib/*.py sarl_lib/*/*.py sarl_lib/*/*.urdf) pyproject.toml environment.lock

.PHONY: help venv lint test test-fast reproduce bench lab lock clean

help:
	@echo "make reproduce [PROFILE=quick|full]  rebuild every table and figure into report/"
	@echo "make chapter CH=ch3 [FORCE=1]        rebuild one chapter (or CH=ch6, CH=ch6_experiments/<run>, CH=tasks/<task>), its page, the index"
	@echo "make test                           ruff, then the test suite (library, notebooks, browser)"
	@echo "make lint                           ruff check and ruff format --check"
	@echo "make test-fast                      all but notebook runs, kill-and-restart fault runs and the browser"
	@echo "make bench                          print name: value benchmark lines"
	@echo "make lab                            JupyterLab with the rating notebook"
	@echo "make lock                           recompile environment.lock from requirements.in"

venv: $(STAMP)
# uv is bootstrapped with one hash-checked pip install of the lock's own uv pin, then installs the whole lock
# with hashes required (seconds, against minutes for pip); the project goes in last, editable, without deps.
$(STAMP): environment.lock pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found; sarl needs CPython 3.11 (pybullet has wheels up to 3.11)"; exit 1; }
	@echo "venv [1/4] $(VENV) with $$($(PYTHON) --version)"
	@rm -rf $(VENV) && $(PYTHON) -m venv $(VENV)
	@echo "venv [2/4] uv from environment.lock (pip, hashes required)"
	@awk '/^uv==/{p=1;print;next} p&&/^[[:space:]]/{print;next} {p=0}' environment.lock > $(VENV)/uv.txt
	@$(PY) -m pip install --quiet --disable-pip-version-check --require-hashes --no-deps -r $(VENV)/uv.txt 2>&1 \
	    | { grep -v "is ignored: it is neither a file nor a directory" || true; }
	@echo "venv [3/4] environment.lock (uv pip sync, hashes required)"
	@$(VENV)/bin/uv pip sync --quiet --compile-bytecode --python $(PY) --require-hashes environment.lock
	@echo "venv [4/4] sarl_lib (editable) and the python3 kernel"
	@$(VENV)/bin/uv pip install --quiet --python $(PY) --no-deps --no-build-isolation -e .
	@$(PY) -m ipykernel install --sys-prefix --name python3 --display-name "Python 3 (sarl)" >/dev/null
	@touch $@

lock: $(STAMP)
	$(VENV)/bin/uv pip compile --quiet --generate-hashes --python-version 3.11.7 \
	    --python-platform x86_64-manylinux_2_28 requirements.in -o environment.lock

# ruff's lint and format checks ([tool.ruff] in pyproject.toml), then the tests.
lint: $(STAMP)
	$(VENV)/bin/ruff check --quiet .
	$(VENV)/bin/ruff format --check --quiet .

test: lint
	$(PY) -m pytest -q

# Everything but the tests marked slow (notebook runs, many rollouts, kill-and-restart fault runs) or browser
# (headless Chromium).
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow and not browser"

bench: $(STAMP)
	$(PY) -m benchmarks

clean:
	rm -rf report .cache

include mk/reproduce.mk
include mk/chapter.mk
include mk/lab.mk
include mk/chapters345.mk
