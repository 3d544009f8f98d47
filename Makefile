# The README's two commands: `make reproduce` and `make test`. Both set everything up first.
SHELL := /bin/bash
PYTHON ?= $(shell command -v python3.11 || command -v python3)
# `PYTHON=python3.12` where python3.12 is a pyenv shim of a version this shell has not selected:
# the newest installed 3.12.x of pyenv's
ifeq ($(shell $(PYTHON) --version >/dev/null 2>&1 && echo runs),)
override PYTHON := $(shell v=$$(pyenv versions --bare 2>/dev/null \
  | grep -E '^$(subst python,,$(notdir $(PYTHON)))\.[0-9]+$$' | sort -V | tail -1); \
  [ -n "$$v" ] && echo "$$(pyenv root)/versions/$$v/bin/$(notdir $(PYTHON))" || echo $(PYTHON))
endif
PYVER := $(shell $(PYTHON) -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null)
ifeq ($(PYVER),)
$(error PYTHON=$(PYTHON) does not run: name an interpreter of Python 3.11, 3.12 or 3.13, e.g. PYTHON=/usr/bin/python3.12)
endif
# the default interpreter's environment is .venv (the README's commands); another one gets its own
VENV ?= $(if $(filter 3.11,$(PYVER)),.venv,.venv-$(PYVER))
PY := $(VENV)/bin/python
UV := $(VENV)/bin/uv
UV_VERSION := 0.13.15
LOCK := requirements.lock
STAMP := $(VENV)/.installed
SETUP_LOG := .state/setup-$(PYVER).log
TORCH := torch==2.13.0
# pip's local wheel folders (this machine keeps torch's CPU build there), for uv too; elsewhere torch
# comes from PyPI, as pip would take it
FIND_LINKS := $(or $(PIP_FIND_LINKS),$(shell $(PYTHON) -m pip config get global.find-links 2>/dev/null))
# Debian packages: open3d needs libusb; MuJoCo's headless rendering needs EGL (Mesa) or OSMesa;
# OpenCV (pulled in by robosuite) needs libGL and glib; the HTML reports are tested in headless chromium.
APT_PACKAGES := libusb-1.0-0 libegl1 libegl-mesa0 libgl1 libosmesa6 libglib2.0-0 chromium
# an installer's chatter goes to the set-up log; on a failure its last lines are shown
quietly = $(1) >> $(SETUP_LOG) 2>&1 || { tail -n 40 $(SETUP_LOG); exit 1; }

.PHONY: setup test test-unit reproduce smoke lint lock clean-state

setup: $(STAMP)

# torch first, pinned, outside the lock: the lock must hold on machines with its CPU build and on
# those that take PyPI's (CUDA) one. Then exactly the locked versions and hashes, then the project.
$(STAMP): pyproject.toml $(LOCK) Makefile
	@missing=$$(for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
	    echo "installing Debian packages: $$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	  else echo "warning: missing Debian packages (install them as root): $$missing"; fi; \
	fi
	@echo "setting up $(VENV) for Python $(PYVER) from $(LOCK) (installer output: $(SETUP_LOG))"
	@mkdir -p .state && : > $(SETUP_LOG)
	@test -x $(PY) || $(call quietly,$(PYTHON) -m venv $(VENV))
	@$(call quietly,$(PY) -m pip install -q uv==$(UV_VERSION))
	@$(call quietly,$(UV) pip install --python $(PY) $(if $(FIND_LINKS),--find-links $(FIND_LINKS)) $(TORCH))
	@$(call quietly,$(UV) pip install --python $(PY) --require-hashes -r $(LOCK))
	@$(call quietly,$(UV) pip install --python $(PY) --no-deps -e .)
	@$(call quietly,$(UV) pip check --python $(PY))
	@touch $(STAMP)

lint: setup
	$(PY) -m ruff check .

test: setup lint
	$(PY) -m pytest -q -ra

# the unit tests alone (not the slow physics and flow tests): what CI runs on the other interpreters
test-unit: setup lint
	$(PY) -m pytest -q -ra -m "not slow"

# refresh the lock after a dependency changes in pyproject.toml: every Python 3.11-3.13 and platform,
# with hashes; torch is left out (installed first, pinned, see setup)
lock: setup
	$(UV) pip compile pyproject.toml --extra dev --universal --python-version 3.11 --generate-hashes \
	  --override <(echo 'torch ; sys_platform == "never"') --no-emit-package torch \
	  --custom-compile-command "make lock" -q -o $(LOCK)

# every table of the paper at reduced counts (reports/paper_quick/); a second run recomputes nothing
reproduce: setup
	$(VENV)/bin/collabot run configs/experiments/paper_quick.yaml

smoke: setup
	$(VENV)/bin/collabot run configs/experiments/smoke.yaml

clean-state:
	rm -rf .state
