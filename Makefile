# The two commands a newcomer types: `make run` and `make test`. Each sets up from nothing.
VENV ?= .venv
PY := $(VENV)/bin/python
SITL := $(VENV)/bin/quad-sitl
PYTHON ?= python3
SCENARIO ?= paper
OUT ?= out

.PHONY: run sim test lint bench sweep clean venv

venv: $(VENV)/.installed

TF2_MSGS := interfaces/tf2_msgs
$(VENV)/.installed: requirements.txt requirements-dev.txt setup.py $(TF2_MSGS)/pyproject.toml \
		$(TF2_MSGS)/CMakeLists.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --disable-pip-version-check -q -r requirements-dev.txt
	@# tf2_msgs is no wheel: built here from its .msg files (cmake, C++ compiler; ~70 s of
	@# CPU). Without it the stack runs with /tf off (quad_common.ros.tf.tf_available says why)
	@echo "make venv: building tf2_msgs ($(TF2_MSGS), 1-5 min)"
	$(PY) -m pip install --disable-pip-version-check -q ./$(TF2_MSGS) \
	  || echo "make venv: tf2_msgs could not be built: /tf is off (see the pip output above)"
	$(PY) -m pip install --disable-pip-version-check -q --no-deps -e .
	touch $@

# The paper scenario, end to end through the four-process ROS 2 graph, with its results table
# (and figure/JSON under out/).
run: venv
	mkdir -p $(OUT)
	$(SITL) run $(SCENARIO) --record --json $(OUT)/$(SCENARIO).json --plot $(OUT)/$(SCENARIO).png

# The same scenario in-process, no ROS (~30x real time).
sim: venv
	mkdir -p $(OUT)
	$(SITL) sim $(SCENARIO) --json $(OUT)/$(SCENARIO)-sim.json --plot $(OUT)/$(SCENARIO)-sim.png

# The suite in a random order (pytest-randomly), its seed printed first: `make test SEED=N`
# repeats an order; every test has a deadline (pytest-timeout, pyproject.toml). It runs on two
# pytest-xdist workers where the machine has two CPUs or more, a file per worker at a time
# (JOBS=0: in this process; JOBS=N: N workers), then the tests marked wallclock (a realtime
# flight, a latency) alone: they measure the machine. docs/testing.md has the times.
ifndef SEED
SEED := $(shell od -An -N2 -tu2 /dev/urandom | tr -d ' ')
endif
JOBS ?= $(shell [ "$$(nproc 2>/dev/null || echo 1)" -ge 2 ] && echo 2 || echo 0)
PYTEST := $(PY) -m pytest -q -p randomly --randomly-seed=$(SEED)
test: venv
	$(PY) -m ruff check .
	@echo "make test: random order, seed $(SEED) (repeat it with: make test SEED=$(SEED))"
	rc=0; \
	$(PYTEST) --durations=15 -n $(JOBS) --dist loadfile -m "not wallclock" || rc=1; \
	echo "make test: the wall-clock tests, alone"; \
	$(PYTEST) --durations=5 -m wallclock || rc=1; \
	exit $$rc

lint: venv
	$(PY) -m ruff check .

bench: venv
	$(PY) bench/bench_core.py
	$(PY) bench/bench_graph.py

sweep: venv
	$(SITL) sweep $(SCENARIO)

clean:
	rm -rf $(VENV) $(OUT) build install log *.egg-info
