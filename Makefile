# grasp_quality: set up a virtual environment with ROS 2 Jazzy from PyPI, test, lint, run the demo.
#
#   make install   # .venv with every runtime and development dependency, package editable,
#                  # the node's kernels compiled into numba's cache
#   make test      # the whole test suite          (PYTEST_ARGS='-k p3' to select)
#   make lint      # only the linter tests (flake8, pep257)
#   make demo      # start the node, send it every msg_examples query, stop it
#   make clean     # remove .venv and colcon's build/, install/, log/

SHELL := /bin/bash

VENV := .venv
VENV_PYTHON := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PYTEST_ARGS ?=

# ROS 2 Jazzy wheels exist only for CPython 3.10-3.12 (x86_64): take the first interpreter in
# that range. The interpreter prints its own path, so a pyenv shim resolves to the real binary.
PYTHON_CANDIDATES := python3.12 python3.11 python3.10 python3
PYTHON_CHECK := import sys; (3, 10) <= sys.version_info[:2] <= (3, 12) or sys.exit(1); \
	print(sys.executable)
PYTHON ?= $(shell for p in $(PYTHON_CANDIDATES); do \
	"$$p" -c '$(PYTHON_CHECK)' 2>/dev/null && break; done)

# Discovery stays on this machine, in a domain of its own unless the caller chose one.
ifndef ROS_DOMAIN_ID
ROS_DOMAIN_ID := $(shell echo $$(( $$$$ % 102 )))
endif
export ROS_DOMAIN_ID
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST

.PHONY: install test lint demo clean

install: $(STAMP)

$(VENV_PYTHON):
	@if [ -z "$(PYTHON)" ]; then \
	  echo 'error: no Python 3.10, 3.11 or 3.12 found (tried $(PYTHON_CANDIDATES)).' >&2; \
	  echo 'ROS 2 Jazzy wheels exist only for CPython 3.10-3.12 on x86_64;' >&2; \
	  echo 'install one of them or run: make PYTHON=/path/to/python3.x install' >&2; \
	  exit 1; \
	fi
	@"$(PYTHON)" -c '$(PYTHON_CHECK)' >/dev/null 2>&1 || { \
	  echo 'error: $(PYTHON) is not CPython 3.10-3.12, which ROS 2 Jazzy wheels need.' >&2; \
	  exit 1; }
	@[ "$$(uname -m)" = x86_64 ] || \
	  echo "warning: ROS 2 Jazzy wheels are built for x86_64, this machine is $$(uname -m)" >&2
	"$(PYTHON)" -m venv $(VENV) || { rm -rf $(VENV); \
	  echo 'error: $(PYTHON) -m venv failed; on Debian or Ubuntu install its venv package' \
	    '(apt install python3.X-venv for your Python 3.X) and run make again' >&2; exit 1; }

# pip >= 25.3 always builds the editable install as a wheel (PEP 660): its console scripts go
# to .venv/bin. An old pip would run `setup.py develop`, which honours setup.cfg's script_dir
# (lib/grasp_quality, for colcon and ros2 run); hence the upgrade first and the check last.
# setuptools stays below 80, as colcon-core requires.
$(STAMP): $(VENV_PYTHON) setup.py setup.cfg package.xml requirements.txt requirements-dev.txt
	$(VENV_PYTHON) -m pip install --upgrade 'pip>=25.3' 'setuptools>=64,<80' wheel
	$(VENV_PYTHON) -m pip install -r requirements-dev.txt
	$(VENV_PYTHON) -m pip install --no-deps --no-build-isolation -e .
	@test -x $(VENV)/bin/grasp-quality || { \
	  echo 'error: pip did not install the grasp-quality script into $(VENV)/bin' >&2; exit 1; }
	$(VENV)/bin/grasp-quality compile
	touch $@

test: install
	@echo "ROS_DOMAIN_ID=$(ROS_DOMAIN_ID) ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"
	$(VENV_PYTHON) -m pytest -q -ra $(PYTEST_ARGS)

lint: install
	$(VENV_PYTHON) -m pytest -q -ra -m linter $(PYTEST_ARGS)

# The node runs in the background with this Makefile's ROS environment; grasp-quality demo
# stops it with SIGINT (and waits for it) whatever happens to the sends.
demo: install
	@echo "ROS_DOMAIN_ID=$(ROS_DOMAIN_ID) ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"
	$(VENV)/bin/grasp-quality demo msg_examples/*.yaml

clean:
	rm -rf $(VENV) build install log *.egg-info
