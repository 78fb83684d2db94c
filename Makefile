# MCSS: set-up, build, demo, tests and benchmarks. `make demo` and `make test` are the two commands a
# newcomer needs; both go through `make setup`, which is idempotent (stamp files: a second run does no
# reinstall and no rebuild unless requirements.txt or a package's build files changed).
SHELL := /bin/bash
.SHELLFLAGS := -o pipefail -c
PYTHON ?= python3.11
VENV := .venv
WS := ros2_ws
PACKAGES := mcss_msgs mcss_core mcss_ros mcss_planning mcss_control mcss_drivers
# DDS never leaves loopback, in every process this Makefile starts.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_LOG_DIR ?= $(CURDIR)/.ros/log
export FASTRTPS_DEFAULT_PROFILES_FILE := $(CURDIR)/config/fastdds_profile.xml
export PYTHONDONTWRITEBYTECODE := 1
# The stability map (spec §2.5) is built once per rig and workspace and cached here.
export MCSS_CACHE_DIR ?= $(CURDIR)/.cache
ENV := source $(WS)/install/setup.bash &&
PYTEST_ARGS ?=
# Everything colcon installs that a --symlink-install does not pick up by itself.
BUILD_INPUTS := $(shell find $(PACKAGES) -type f \( -name package.xml -o -name setup.py -o -name setup.cfg \
	-o -name CMakeLists.txt -o -name '*.msg' -o -name '*.srv' -o -name '*.action' -o -path '*/resource/*' \
	-o -path '*/config/*' -o -path '*/launch/*' \) 2>/dev/null)

.PHONY: setup build demo test bench clean distclean
setup: $(VENV)/.installed $(WS)/install/.built

$(VENV)/.installed: requirements.txt tools/venv_ros_fix.py config/fastdds_profile.xml
	@test -x $(VENV)/bin/python || { echo "setup: creating $(VENV) with $(PYTHON)"; $(PYTHON) -m venv $(VENV); }
	@echo "setup: installing pinned requirements (requirements.txt)"
	@$(VENV)/bin/python -m pip install --disable-pip-version-check --no-input -q -r requirements.txt 2>&1 \
		| { grep -v "^WARNING: Location 'file:" || true; }
	@$(VENV)/bin/python tools/venv_ros_fix.py $(VENV) config/fastdds_profile.xml
	@touch $@

$(WS)/install/.built: $(VENV)/.installed $(BUILD_INPUTS)
	@echo "setup: colcon build of $(WS)"
	@source $(VENV)/local_setup.bash && cd $(WS) && colcon build --symlink-install \
		--event-handlers console_cohesion- status- summary+ \
		--cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE=$(CURDIR)/$(VENV)/bin/python > ../.colcon-build.log 2>&1 \
		|| { tail -n 60 ../.colcon-build.log; echo "setup: colcon build failed (full log: .colcon-build.log)"; exit 1; }
	@touch $@

build: setup

demo: setup
	@$(ENV) python -m mcss_control.cli demo

test: setup
	@$(ENV) python -m pytest $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests; that is a failure here"; exit 1; fi; exit $$rc

bench: setup
	@$(ENV) python -m mcss_control.cli bench table4 --static --runs $(or $(RUNS),100)

clean:
	rm -rf $(WS)/build $(WS)/install $(WS)/log .colcon-build.log

distclean: clean
	rm -rf $(VENV) .ros
