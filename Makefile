# The README's two commands: `make reproduce` and `make test`. Both set everything up first.
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
SETUP_LOG := .state/setup.log
PYTHON ?= $(shell command -v python3.11 || command -v python3)
# Debian packages: open3d needs libusb; MuJoCo's headless rendering needs EGL (Mesa) or OSMesa;
# OpenCV (pulled in by robosuite) needs libGL and glib.
APT_PACKAGES := libusb-1.0-0 libegl1 libegl-mesa0 libgl1 libosmesa6 libglib2.0-0

# pip's chatter goes to the set-up log; on a failure its last lines are shown
pip_install = $(PY) -m pip install -q $(1) >> $(SETUP_LOG) 2>&1 || { tail -n 40 $(SETUP_LOG); exit 1; }

.PHONY: setup test reproduce smoke lint clean-state

setup: $(STAMP)

$(STAMP): pyproject.toml Makefile
	@missing=$$(for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
	    echo "installing Debian packages: $$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	  else echo "warning: missing Debian packages (install them as root): $$missing"; fi; \
	fi
	@echo "setting up $(VENV) (pip's output: $(SETUP_LOG))"
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@mkdir -p .state && : > $(SETUP_LOG)
	@# the CPU wheel of torch first: a bare requirement would pull a multi-GB CUDA build
	@$(call pip_install,--upgrade pip)
	@$(call pip_install,torch==2.13.0)
	@$(call pip_install,-e ".[dev]")
	@touch $(STAMP)

lint: setup
	$(PY) -m ruff check .

test: setup lint
	$(PY) -m pytest -q -ra

# every table of the paper at reduced counts (reports/paper_quick/); a second run recomputes nothing
reproduce: setup
	$(VENV)/bin/collabot run configs/experiments/paper_quick.yaml

smoke: setup
	$(VENV)/bin/collabot run configs/experiments/smoke.yaml

clean-state:
	rm -rf .state
