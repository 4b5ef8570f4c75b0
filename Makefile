# explauto-bimanual: the two commands are `make demo` and `make test`.
# Both create .venv and install everything on first use (Python 3.10/3.11 + pip).

SHELL := /bin/bash
PYTHON ?= $(shell command -v python3.11 || command -v python3.10 || command -v python3)
VENV ?= .venv
VPY := $(VENV)/bin/python
STAMP := $(VENV)/.explauto-bimanual-installed
BUILD_CONSTRAINTS := $(CURDIR)/build-constraints.txt
DEMO_OUT ?= demo-output

.PHONY: install test demo lint benchmarks check-python numpy1-test clean

install: $(STAMP)

check-python:
	@$(PYTHON) -c 'import sys; v = sys.version_info[:2]; sys.exit(0 if v in ((3, 10), (3, 11)) else "explauto-bimanual needs CPython 3.10 or 3.11 (explauto 1.4.0 cannot be built on %d.%d); run e.g. `make PYTHON=python3.11 ...`" % v)'

# explauto 1.4.0 is an sdist that only builds with setuptools<58 (use_2to3):
# PIP_CONSTRAINT reaches the build environment on pip < 25.3, PIP_BUILD_CONSTRAINT on pip >= 25.3.
# It is installed on its own first because this package's build backend needs setuptools>=64.
$(STAMP): setup.cfg pyproject.toml build-constraints.txt
	@$(MAKE) --no-print-directory check-python PYTHON="$(PYTHON)"
	test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	PIP_CONSTRAINT=$(BUILD_CONSTRAINTS) PIP_BUILD_CONSTRAINT=$(BUILD_CONSTRAINTS) \
		$(VPY) -m pip install --quiet "explauto==1.4.0"
	$(VPY) -m pip install --quiet -e ".[test]"
	$(VPY) -c "import explauto_bimanual, explauto; print('explauto', explauto.__version__, 'ready for explauto-bimanual', explauto_bimanual.__version__)"
	touch $(STAMP)

lint: install
	$(VENV)/bin/ruff check .

test: install
	$(VENV)/bin/ruff check .
	$(VPY) -m pytest

demo: install
	$(VENV)/bin/explauto-bimanual demo --out $(DEMO_OUT)

benchmarks: install
	$(VPY) -m benchmarks

# Run the compatibility tests against numpy 1.26 in a separate environment.
numpy1-test:
	$(MAKE) --no-print-directory install VENV=.venv-numpy1
	.venv-numpy1/bin/python -m pip install --quiet "numpy<2"
	.venv-numpy1/bin/python -m pytest tests/compat -q

clean:
	rm -rf $(VENV) .venv-numpy1 build dist *.egg-info .pytest_cache .ruff_cache
