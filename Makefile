# omnicrawler: `make demo` runs the main job, `make test` the whole suite (ruff + pytest).
# Both create .venv from PyPI if it is missing; nothing needs to be installed by hand.
SHELL := /bin/bash
.SHELLFLAGS := -o pipefail -c
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

# DDS traffic never leaves loopback; every run gets its own domain id (0..101 is the safe range).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= $(shell echo $$(( $$$$ % 100 + 1 )))
export RMW_IMPLEMENTATION ?= rmw_fastrtps_cpp
export MPLBACKEND := Agg

.PHONY: demo test lint bench venv clean

venv: $(STAMP)

$(STAMP): setup.cfg pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# The paper's headline in sim (docs/bringup.md, "make demo"): springs designed for μ 0.7 hold
# the robot at μ 0.7 and slip at 0.55; SEA torque control clamping online for design μ 0.55
# (from the robot's own joint states and IMU) holds and climbs 0.5 m at 0.1 m/s. Plots and
# rosbag2 (MCAP) bags of each run go to out/. The four steps are independent and run two at a
# time (one per core), each on its own ROS domain; each step's output is printed whole when it
# ends, then the three verdicts in order.
DEMO_RUN := $(BIN)/omnicrawler run --speed 0.1 --settle 0.5
DEMO_STEPS := demo-sea demo-springs-mu070 demo-springs-mu055 demo-design
demo_domain = $$(( ($(ROS_DOMAIN_ID) + $(1)) % 100 + 1 ))
.PHONY: $(DEMO_STEPS)
$(DEMO_STEPS): | $(STAMP) out

out:
	mkdir -p out

demo: $(STAMP) | out
	rm -rf out/bag_springs_mu070 out/bag_springs_mu055 out/bag_sea_mu055
	@$(MAKE) --no-print-directory -j2 --output-sync=target $(DEMO_STEPS)
	@echo "== the headline"
	@for run in springs_mu070 springs_mu055 sea_mu055; do \
	  printf '%-14s %s\n' "$$run:" "$$(grep -m1 -o 'verdict: .*' out/demo_$$run.txt)"; done

demo-design:
	@echo "== the spring design of the demo robot (config/run.yaml springs)"
	$(BIN)/omnicrawler stiffness --diameter 0.075 --mu 0.7 --model paper --margin 1.1
	$(BIN)/omnicrawler stiffness --sweep --plot out/stiffness_sweep.png

demo-springs-mu070:
	@echo "== spring-only robot (springs for mu 0.7, margin 1.1) at mu 0.7"
	ROS_DOMAIN_ID=$(call demo_domain,1) $(DEMO_RUN) --scenario vertical_acrylic --sea off \
	  --duration 2.5 --plot out/springs_mu070.png --log out/bag_springs_mu070 \
	  | tee out/demo_springs_mu070.txt

demo-springs-mu055:
	@echo "== the same robot at mu 0.55 (glossy)"
	ROS_DOMAIN_ID=$(call demo_domain,2) $(DEMO_RUN) --scenario vertical_glossy --sea off \
	  --duration 2.5 --plot out/springs_mu055.png --log out/bag_springs_mu055 \
	  | tee out/demo_springs_mu055.txt

demo-sea:
	@echo "== SEAs at J2/J3, torque control clamping online for design mu 0.55"
	ROS_DOMAIN_ID=$(call demo_domain,3) $(DEMO_RUN) --scenario vertical_glossy --sea on \
	  --design-mu 0.55 --duration 5.7 --plot out/sea_mu055.png --log out/bag_sea_mu055 \
	  | tee out/demo_sea_mu055.txt

# Every benchmark in bench/ (long: the envelope alone takes most of it), one table at the end;
# each one's JSON in out/bench/. `make bench BENCH_ARGS="--skip envelope"` leaves one out.
bench: $(STAMP)
	$(BIN)/python bench/all.py --out out/bench $(BENCH_ARGS)

lint: $(STAMP)
	$(BIN)/ruff check src test bench launch docs
	$(BIN)/lint-imports

test: lint
	$(BIN)/python -m pytest

clean:
	rm -rf $(VENV) out build install log .pytest_cache .ruff_cache
