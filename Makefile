# The two commands a newcomer needs: `make demo` and `make test` (each runs `make setup` first).
SHELL := /bin/bash
.DEFAULT_GOAL := help
PYTEST_ARGS ?= tests/
PYTEST_TIMEOUT ?= 300

.PHONY: help setup test demo clean

help:
	@echo "make setup  - create .venv, install the pinned deps, fix the ROS wheels, colcon build"
	@echo "make demo   - set up, then fly a greedy mission over ROS 2 into runs/demo (bag, summary, pictures)"
	@echo "make test   - set up, then run the tests (PYTEST_ARGS='tests/test_x.py -k name' to select)"
	@echo "make clean  - remove .venv build install log runs"

setup:
	@bash tools/setup_workspace.sh

# The tests run in the venv with the workspace sourced the usual ROS way (not `set -u` safe);
# the wheels' library path is set once here so that no Python process re-executes itself.
test: setup
	@set -eo pipefail; source .venv/bin/activate; source install/setup.bash; \
	 export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1 \
	   LD_LIBRARY_PATH="$$(env -u _ROS_WHEELS_BOOTSTRAP_COMPLETE .venv/bin/python -c 'import os; print(os.environ["LD_LIBRARY_PATH"])')"; \
	 .venv/bin/python -m pytest -p no:cacheprovider --timeout=$(PYTEST_TIMEOUT) $(PYTEST_ARGS)

demo: setup
	.venv/bin/uav-coverage run --ros --scenario scenarios/demo.yaml --policy greedy --out runs/demo

clean:
	rm -rf .venv build install log runs
