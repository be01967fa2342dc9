# Developer and CI entry points of hvi_ros (GNU make).
#
#   make demo    run the closed-loop experiment, writing into results/
#   make test    run the test suite
#   make bench   run every bench/*.py script in order (BENCH_ARGS=--quick: short)
#   make lint    ament_flake8 and ament_pep257, as ROS CI runs them
#   make clean   remove generated files (keeps .venv); distclean removes it too
#
# Every target first makes sure .venv holds the pinned requirements and an
# editable install of the package. The stamp file is named after a hash of
# the files that define that environment, so it is reinstalled only when one
# of them changes.

SHELL := /bin/bash
.SHELLFLAGS := -euo pipefail -c
.DEFAULT_GOAL := test
.DELETE_ON_ERROR:

PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV := .venv
VENV_PYTHON := $(VENV)/bin/python
ENV_FILES := requirements.txt requirements-dev.txt setup.py setup.cfg
ENV_HASH := $(shell cat $(ENV_FILES) | sha256sum | cut -c1-16)
STAMP := $(VENV)/.installed-$(ENV_HASH)

PYTEST_ARGS ?= -q
DEMO_ARGS ?=
BENCH_ARGS ?=
# Output folders that lint skips and clean removes (results/: demo and bench).
GENERATED := build install log results

# Tests that start ROS processes must not discover other hosts.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: demo test bench lint clean distclean

# The editable install goes through PEP 660, so its console scripts land in
# .venv/bin (setup.cfg's ROS script_dir applies only to `setup.py develop`).
$(STAMP): $(ENV_FILES)
	test -x $(VENV_PYTHON) || $(PYTHON) -m venv $(VENV)
	$(VENV_PYTHON) -m pip install --quiet --progress-bar off -r requirements-dev.txt
	$(VENV_PYTHON) -m pip install --quiet --no-deps --no-build-isolation --use-pep517 -e .
	rm -f $(VENV)/.installed-*
	touch $@

demo: $(STAMP)
	$(VENV)/bin/hvi-experiment $(DEMO_ARGS)

# pytest's own exit status goes through unchanged: 5 (no tests collected)
# fails the target like any other non-zero status.
test: $(STAMP)
	$(VENV_PYTHON) -m pytest $(PYTEST_ARGS) test

# BENCH_ARGS go to every script: `make bench BENCH_ARGS=--quick` for a short run.
bench: $(STAMP)
	@shopt -s nullglob; scripts=(bench/*.py); \
	if (( $${#scripts[@]} == 0 )); then echo 'no bench/*.py scripts'; exit 0; fi; \
	started=$$SECONDS; \
	for script in "$${scripts[@]}"; do \
	    echo "== $$script"; begun=$$SECONDS; $(VENV_PYTHON) "$$script" $(BENCH_ARGS); \
	    echo "== $$script took $$((SECONDS - begun)) s"; \
	done; \
	echo "== make bench took $$((SECONDS - started)) s"

# Both linters check every Python file of the checkout, as test_flake8 and
# test_pep257 do; both run even when the first one fails.
lint: $(STAMP)
	@status=0; \
	$(VENV)/bin/ament_flake8 --exclude $(GENERATED) || status=1; \
	$(VENV)/bin/ament_pep257 --exclude $(GENERATED) || status=1; \
	exit $$status

clean:
	rm -rf $(GENERATED) .pytest_cache .hypothesis *.egg-info
	find hvi_ros test $(wildcard bench) -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)
