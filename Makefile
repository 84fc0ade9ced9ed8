# omnicrawler: `make demo` runs the main job, `make test` the whole suite (ruff + pytest).
# Both create .venv from PyPI if it is missing; nothing needs to be installed by hand.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

# DDS traffic never leaves loopback; every run gets its own domain id (0..101 is the safe range).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= $(shell echo $$(( $$$$ % 100 + 1 )))
export RMW_IMPLEMENTATION ?= rmw_fastrtps_cpp
export MPLBACKEND := Agg

.PHONY: demo test lint venv clean

venv: $(STAMP)

$(STAMP): setup.cfg pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p out
	$(BIN)/omnicrawler stiffness --diameter 0.075 --mu 0.7
	$(BIN)/omnicrawler stiffness --sweep --plot out/stiffness_sweep.png

lint: $(STAMP)
	$(BIN)/ruff check src test bench launch

test: lint
	$(BIN)/python -m pytest

clean:
	rm -rf $(VENV) out build install log .pytest_cache .ruff_cache
