# explauto-bimanual: the two commands are `make demo` and `make test`.
# Both create .venv and install everything on first use (CPython 3.10 to 3.14 + pip).

SHELL := /bin/bash
# The newest supported interpreter present, or the one PYTHON= names (python3.13, 3.13 or a path), found
# by build_support/find-python (which also finds versions pyenv installed without activating them).
SUPPORTED_CHECK := import sys; sys.exit(not (3, 10) <= sys.version_info[:2] <= (3, 14))
PYTHON ?=
FIND_PYTHON := $(dir $(abspath $(lastword $(MAKEFILE_LIST))))build_support/find-python
override PYTHON := $(shell $(FIND_PYTHON) $(PYTHON) || echo $(PYTHON))
VENV ?= .venv
VPY := $(VENV)/bin/python
STAMP := $(VENV)/.explauto-bimanual-installed
FISSIX_PLUGIN := build_support/explauto-fissix
# The suite runs on every core (pytest-xdist; tests that time or pin processes are still exact under it);
# `make test PYTEST_ARGS=-n0` runs it in one process.
PYTEST_ARGS ?= -n auto --dist worksteal
DEMO_OUT ?= demo-output

.PHONY: install test demo lint benchmarks check-python numpy1-test clean

install: $(STAMP)

check-python:
	@test -n "$(PYTHON)" || { echo "explauto-bimanual needs CPython 3.10 to 3.14; none found on PATH (set PYTHON=...)" >&2; exit 1; }
	@$(PYTHON) -c '$(SUPPORTED_CHECK)' || { echo "explauto-bimanual needs CPython 3.10 to 3.14; $(PYTHON) is $$($(PYTHON) --version 2>&1)" >&2; exit 1; }

# explauto 1.4.0 is an sdist whose setup.py asks for setuptools' removed use_2to3:
# the explauto-fissix setuptools plugin converts it with fissix instead, so it is
# built in the venv without build isolation, after the plugin is installed.
# pip is upgraded first so that every Python builds a wheel (PEP 517): the pip
# bundled with 3.10 falls back to `setup.py install`, which writes no .pyc files
# under PYTHONDONTWRITEBYTECODE, so explauto's cma.py SyntaxWarnings come back at each import.
$(STAMP): setup.cfg pyproject.toml $(FISSIX_PLUGIN)/pyproject.toml $(FISSIX_PLUGIN)/explauto_fissix.py
	@$(MAKE) --no-print-directory check-python PYTHON="$(PYTHON)"
	test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --upgrade pip
	$(VPY) -m pip install --quiet ./$(FISSIX_PLUGIN)
	$(VPY) -m pip install --quiet --no-build-isolation "explauto==1.4.0"
	$(VPY) -m pip install --quiet -e ".[test]"
	$(VPY) -c "import sys, explauto_bimanual, explauto; print('explauto', explauto.__version__, 'ready for explauto-bimanual', explauto_bimanual.__version__, 'on Python', sys.version.split()[0])"
	touch $(STAMP)

lint: install
	$(VENV)/bin/ruff check .

test: install
	$(VENV)/bin/ruff check .
	$(VPY) -m mypy --cache-dir $(VENV)/.mypy_cache
	$(VPY) -m pytest $(PYTEST_ARGS)

demo: install
	$(VENV)/bin/explauto-bimanual demo --out $(DEMO_OUT)

benchmarks: install
	$(VPY) -m benchmarks

# Run the compatibility tests against numpy 1.26 in a separate environment
# (numpy 1.26 has wheels for Python 3.10 to 3.12 only).
NUMPY1_PYTHON ?= $(shell for v in 3.12 3.11 3.10; do $(FIND_PYTHON) $$v && break; done)
numpy1-test:
	@test -n "$(NUMPY1_PYTHON)" || { echo "numpy1-test needs Python 3.10 to 3.12 (NUMPY1_PYTHON=...)" >&2; exit 1; }
	$(MAKE) --no-print-directory install VENV=.venv-numpy1 PYTHON="$(NUMPY1_PYTHON)"
	.venv-numpy1/bin/python -m pip install --quiet "numpy<2"
	.venv-numpy1/bin/python -m pytest tests/compat -q

clean:
	rm -rf $(VENV) .venv-numpy1 build dist *.egg-info build_support/*/build build_support/*/*.egg-info .pytest_cache .ruff_cache
