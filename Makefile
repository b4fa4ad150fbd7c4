# Two commands on a fresh machine: `make demo` (the main job) and `make test`.
# Both bootstrap .venv, build + install the interfaces (msg_defs/) into it and install this
# package editable. Every step is stamped, so a second run with nothing changed costs seconds.

PYTHON   ?= python3
VENV     := .venv
PY       := $(VENV)/bin/python
PIP      := $(PY) -m pip --disable-pip-version-check -q
STAMPS   := $(VENV)/.stamps
IFACE_BUILD := build/grasp_interfaces
IFACE_TOOLS := msg_defs/build_into_venv.sh msg_defs/cmake/pip_wheel_fixup.cmake
MSG_FILES := $(wildcard msg_defs/msg/*.msg msg_defs/srv/*.srv msg_defs/action/*.action) msg_defs/CMakeLists.txt msg_defs/package.xml
# Stand-ins for distro interface packages (msg_defs/compat/<name>, only the types used here,
# definitions identical to upstream). Each is built into the venv only when `import <name>`
# fails, so in a ROS environment the distro's package is used; the `.ours` stamp remembers
# that the venv's copy is ours, so an edited definition is rebuilt rather than taken for the
# environment's.
COMPAT_PKGS := tf2_msgs control_msgs
COMPAT_STAMPS := $(COMPAT_PKGS:%=$(STAMPS)/compat-%)
PYTEST_ARGS ?=
# Two workers (each claims its own ROS domain in test/conftest.py; loadfile keeps a module's
# shared graph on one worker). Measured on a clean clone, load ~3: 27.3 min for the whole suite
# (session 5), 15.3 min (927 tests, session 6); serially 58 min (CI of stop 20).
# `make test PYTEST_XDIST=` runs it serially. --no-loadscope-reorder: modules go out in the
# order test/conftest.py sorts them (the `long` ones first), not xdist's most-tests-first, which
# left the few-test, minutes-long modules (colcon build, SDM basin) for the end, run alone.
PYTEST_XDIST ?= -n 2 --dist loadfile --no-loadscope-reorder
# A test that hung (pytest-timeout failed it, or test/suite_watchdog.py ended its stuck worker)
# runs once more, shown as R with its report printed; any other failure is never rerun, and a
# test that hangs twice fails. `make test PYTEST_RERUN=` runs without the rerun.
PYTEST_RERUN ?= --reruns 1 --only-rerun "crashed while running" --only-rerun "from pytest-timeout"
# This machine's environment sets PYTHONDONTWRITEBYTECODE=1: then every test process and every
# node a test launches recompiles the package from source and pytest re-rewrites every test
# module's asserts (~20 s of a collection). Bytecode caches are wanted here.
unexport PYTHONDONTWRITEBYTECODE
# make test writes a per-test timeline (worker, start, end, CPU incl. the nodes it launched) and
# prints per-worker span, CPU and the tail at the end (test/timeline.py): where the time goes.
TEST_TIMELINE ?= $(CURDIR)/build/test-timeline
DEMO_OUT ?= runs/demo-$(shell date +%Y%m%d-%H%M%S)

.PHONY: setup chromium test test-unit test-integration demo bench lint lock clean

setup: $(STAMPS)/editable

$(STAMPS)/venv:
	@$(PYTHON) -c 'import sys; assert sys.version_info[:2] == (3, 11), "Python 3.11 required, got " + sys.version' 
	@$(PYTHON) -m venv $(VENV) || { echo "venv failed: trying apt-get install python3-venv"; \
	  apt-get install -y python3-venv >/dev/null && $(PYTHON) -m venv $(VENV); }
	@$(PIP) install --upgrade pip
	@mkdir -p $(STAMPS) && touch $@

$(STAMPS)/requirements: $(STAMPS)/venv requirements.lock
	@echo "[setup] installing pinned requirements (requirements.lock)"
	@$(PIP) install -r requirements.lock > $(STAMPS)/pip.log 2>&1 || { grep -v "is ignored" $(STAMPS)/pip.log | tail -n 30; exit 1; }
	@$(PY) -c "import rclpy, pybullet, numpy, rosbags, mcap" 
	@touch $@

# grasp_interfaces is compiled once: by the README's colcon command in $(COLCON_WS), which
# test/test_colcon_build.py runs again there (an incremental build of both packages) and
# checks, and installed into the venv from that build (cmake --install --prefix: the same 695
# files as build_into_venv.sh installs; compared, equal but for build paths, the order of two
# includes in the generated *__description.c, ament_index's parent_prefix_path, the egg-info's
# SOURCES.txt and local_setup.sh's default AMENT_CURRENT_PREFIX, unused with pip ROS). Before,
# the suite's colcon test compiled them a second time (~160 s of CPU, 156 s of a worker).
COLCON_WS := build/colcon_ws
COLCON_ENV := PATH=$(CURDIR)/$(VENV)/bin:$$PATH AMENT_PREFIX_PATH=$(CURDIR)/$(VENV) \
  CMAKE_PREFIX_PATH=$(CURDIR)/$(VENV) MAKEFLAGS=-j2
$(STAMPS)/interfaces: $(STAMPS)/requirements $(MSG_FILES) $(IFACE_TOOLS)
	@echo "[setup] building grasp_interfaces (msg_defs/, colcon in $(COLCON_WS)) into $(VENV)"
	@command -v cmake >/dev/null || $(PIP) install cmake
	@mkdir -p $(COLCON_WS)/src && ln -sfn $(CURDIR) $(COLCON_WS)/src/grasp_nodes
	@cd $(COLCON_WS) && $(COLCON_ENV) colcon build --base-paths src/grasp_nodes \
	  src/grasp_nodes/msg_defs --packages-select grasp_interfaces --cmake-args \
	  -DBUILD_TESTING=OFF -DPython3_EXECUTABLE=$(CURDIR)/$(VENV)/bin/python > colcon.log 2>&1 \
	  || { tail -n 30 colcon.log; exit 1; }
	@cmake --install $(COLCON_WS)/build/grasp_interfaces --prefix $(VENV) \
	  > $(COLCON_WS)/install-venv.log 2>&1 || { tail -n 30 $(COLCON_WS)/install-venv.log; exit 1; }
	@$(PY) -c "import grasp_interfaces.msg, grasp_interfaces.srv, grasp_interfaces.action"
	@touch $@

.SECONDEXPANSION:
$(STAMPS)/compat-%: $(STAMPS)/requirements $(IFACE_TOOLS) $$(shell find msg_defs/compat/$$* -type f)
	@if [ ! -e $@.ours ] && $(PY) -c "import $*" 2>/dev/null; then \
	  echo "[setup] $*: using the environment's ($$($(PY) -c 'import $*, os; print($*.__path__[0])'))"; \
	else \
	  echo "[setup] building the $* stand-in (msg_defs/compat/$*) into $(VENV)"; \
	  msg_defs/build_into_venv.sh msg_defs/compat/$* build/compat/$* $(VENV) && touch $@.ours && \
	  $(PY) -c "import $*.msg"; \
	fi
	@touch $@

$(STAMPS)/editable: $(STAMPS)/interfaces $(COMPAT_STAMPS) setup.py setup.cfg package.xml grasp_nodes/node_catalog.py
	@echo "[setup] installing grasp_nodes (editable)"
	@$(PIP) install --no-deps --no-build-isolation -e . > $(STAMPS)/editable.log 2>&1 || { grep -v "is ignored" $(STAMPS)/editable.log | tail -n 30; exit 1; }
	@cd / && $(CURDIR)/$(PY) -c "import grasp_nodes, sim_bridge"
	@touch $@

# Headless Chromium for the browser test of the reproduction report's index.html
# (test/experiments/test_report_html.py): Debian's chromium-headless-shell without recommends
# (18 packages, ~86 MB download; measured 53 s here at load ~5). Nothing to do once a chromium
# is on PATH. If apt-get cannot install it (not root, no network) this says so and the test is
# skipped with that reason; the rest of `make test` still runs.
CHROMIUM_PKG := chromium-headless-shell
APT_GET := $(if $(filter 0,$(shell id -u)),,sudo -n )apt-get
chromium:
	@if command -v chromium-headless-shell >/dev/null 2>&1 || command -v chromium >/dev/null 2>&1; then :; \
	else \
	  echo "[setup] installing $(CHROMIUM_PKG) (apt-get, for the report's browser test)"; \
	  mkdir -p build; \
	  { DEBIAN_FRONTEND=noninteractive $(APT_GET) install -y -q --no-install-recommends $(CHROMIUM_PKG) || \
	    { $(APT_GET) update -q && DEBIAN_FRONTEND=noninteractive $(APT_GET) install -y -q --no-install-recommends $(CHROMIUM_PKG); }; \
	  } > build/chromium-apt.log 2>&1 && echo "[setup] $$(chromium-headless-shell --version 2>/dev/null)" || \
	  { tail -n 5 build/chromium-apt.log; \
	    echo "[setup] WARNING: could not install $(CHROMIUM_PKG) with apt-get (build/chromium-apt.log);" \
	         "test_index_html_renders_in_headless_chromium will be skipped"; }; \
	fi

# The mapper's numba kernels compiled into numba's cache (beside their sources) once per change
# of them, before the suite: otherwise every test worker and mapper node that starts before
# the cache exists compiles them again (~30-40 s of CPU each, measured).
NUMBA_SOURCES := $(addprefix grasp_nodes/core/space_sweeper/,tree_kernels.py finger_geometry.py warm_kernels.py)
$(STAMPS)/numba-cache: $(STAMPS)/editable $(NUMBA_SOURCES)
	@echo "[setup] compiling the space_sweeper kernels into numba's cache"
	@$(PY) -m grasp_nodes.core.space_sweeper.warm_kernels
	@touch $@

test: setup chromium $(STAMPS)/numba-cache
	@GRASP_TEST_TIMELINE=$(TEST_TIMELINE) $(PY) -m pytest -q $(PYTEST_XDIST) $(PYTEST_RERUN) --durations=10 $(PYTEST_ARGS)

test-unit: setup $(STAMPS)/numba-cache
	@$(PY) -m pytest -q -m unit $(PYTEST_XDIST) $(PYTEST_ARGS)

test-integration: setup chromium $(STAMPS)/numba-cache
	@$(PY) -m pytest -q -m integration $(PYTEST_XDIST) $(PYTEST_RERUN) --durations=10 $(PYTEST_ARGS)

demo: setup
	@$(VENV)/bin/grasp demo --record $(DEMO_OUT)

bench: setup
	@$(PY) bench/run.py --out bench/results.json

lint: setup
	@$(VENV)/bin/ruff check .

lock: $(STAMPS)/venv
	@$(PIP) install -r requirements.in
	@$(PY) tools/lock_requirements.py > requirements.lock

clean:
	rm -rf $(VENV) build install log
