# The two commands a newcomer types: `make run` and `make test`. Each sets up from nothing.
VENV ?= .venv
PY := $(VENV)/bin/python
SITL := $(VENV)/bin/quad-sitl
PYTHON ?= python3
SCENARIO ?= paper
OUT ?= out

.PHONY: run sim test lint bench sweep clean venv

venv: $(VENV)/.installed

$(VENV)/.installed: requirements.txt requirements-dev.txt setup.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --disable-pip-version-check -q -r requirements-dev.txt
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

test: venv
	$(PY) -m ruff check .
	$(PY) -m pytest -q --durations=15

lint: venv
	$(PY) -m ruff check .

bench: venv
	$(PY) bench/bench_core.py
	$(PY) bench/bench_graph.py

sweep: venv
	$(SITL) sweep $(SCENARIO)

clean:
	rm -rf $(VENV) $(OUT) build install log *.egg-info
