# Two commands on a fresh machine: `make run` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: run render test test-fast bench clean

$(STAMP): setup.py setup.cfg package.xml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[ros,test]"
	# colcon, for the test that builds the package the ROS way (wants setuptools < 80)
	$(PY) -m pip install -q "setuptools<80" colcon-core colcon-ros colcon-bash
	touch $@

## the main job: the node on the built-in default scene (Ctrl-C to stop)
run: $(STAMP)
	$(VENV)/bin/pixelsand_node --ros-args -p status_period:=5.0

## the default scene rendered to out/render.gif, stats as JSON
render: $(STAMP)
	$(VENV)/bin/pixelsand render --out out/render.gif

## the whole test suite, slow cases included
test: $(STAMP)
	$(PY) -m pytest -q

## the suite without the cases marked slow
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

bench: $(STAMP)
	$(VENV)/bin/pixelsand bench

clean:
	rm -rf $(VENV) build install log out *.egg-info
