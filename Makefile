# Two commands on a fresh machine: `make run` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
# test processes in parallel (pytest-xdist; a module's tests stay on one worker): most tests wait on
# nodes and frames, so two keep two cores busy
TEST_WORKERS ?= 2
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: run warm render test test-fast bench scene-images clean

$(STAMP): setup.py setup.cfg package.xml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[ros,test]"
	# colcon, for the test that builds the package the ROS way (wants setuptools < 80)
	$(PY) -m pip install -q "setuptools<80" colcon-core colcon-ros colcon-bash
	touch $@

## the main job: the node on the built-in default scene (Ctrl-C to stop), the CPU step compiled first
run: warm
	$(VENV)/bin/pixelsand_node --ros-args -p status_period:=5.0

## compile the CPU backend's step for every shipped scene (a progress bar; quick once cached)
warm: $(STAMP)
	$(VENV)/bin/pixelsand warm

## the default scene rendered to out/render.gif, stats as JSON
render: $(STAMP)
	$(VENV)/bin/pixelsand render --out out/render.gif

## the whole test suite, slow cases included (the shipped scenes' CPU step compiled first, as make run does)
test: warm
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadscope

## the suite without the cases marked slow
test-fast: warm
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadscope -m "not slow"

bench: $(STAMP)
	$(VENV)/bin/pixelsand bench

## the README's scene pictures: three frames of each built-in scene, first to last
SCENE_SECONDS := fireworks=5 fountain=6 colorsort=12 dune=10 logo=8 hourglass=40 display=12 original=12 sandbox=11
scene-images: $(STAMP)
	for pair in $(SCENE_SECONDS); do name=$${pair%%=*}; secs=$${pair#*=}; \
	  $(VENV)/bin/pixelsand render --scene $$name --fps 10 --frames $$((secs * 10)) --sheet 3 \
	    --out docs/images/$$name.png > /dev/null || exit 1; done
	$(VENV)/bin/pixelsand render --frames 240 --sheet 3 --out docs/images/default_frames.png > /dev/null
	$(VENV)/bin/pixelsand render --frames 240 --out docs/images/default.gif > /dev/null

clean:
	rm -rf $(VENV) build install log out *.egg-info
