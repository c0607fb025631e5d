# The two commands: `make demo` (set up if needed, run the main job) and `make test`.
# Every target that runs project code calls `setup` first; it is idempotent and fast when
# nothing changed. VENV overrides the venv location (default .venv).

SHELL := /bin/bash
PYTHON ?= python3
VENV ?= $(CURDIR)/.venv
export VENV
IN_ENV := source $(CURDIR)/env.sh &&

.PHONY: setup demo test lint bench experiments experiment lock clean

setup:
	@$(PYTHON) tools/setup_env.py --venv $(VENV)

# LOCKSTEP=1: the deterministic mode (each cycle waits for its command), as the experiments.
# LINK=fri_udp: the loop through FRI 1.0 over UDP (lwr_sim as the KRC, lwr_fri), not DDS;
# LINK=fri_udp_direct: the same datagrams answered by the controller itself (no lwr_fri).
LOCKSTEP ?=
LINK ?= dds
demo: setup
	@$(IN_ENV) python -m saip_experiments.demo $(if $(LOCKSTEP),--clock lockstep) --link $(LINK)

experiments: setup
	@$(IN_ENV) python -m saip_experiments.experiments

experiment: setup
	@$(IN_ENV) python -m saip_experiments.experiments $(NAME)

# Each package's own tests through `colcon test` (as a ROS user runs them), then the
# cross-package tests of test/; every test once, and the target fails if either part does.
# `colcon test-result` then counts both (the second part's JUnit file is under build/ too).
# drop_test_deps (a colcon-core feature flag): a package's tests need its dependencies
# installed, not tested first; without it they run along the dependency chain, mostly on
# one CPU (65 against 48 s, docs/performance.md). A colcon without the flag ignores it.
# TEST_WORKERS: the packages' tests run that many packages at once (colcon), and the test/
# modules that many at once (pytest-xdist; a module's tests stay together, in one worker,
# each worker in its own ROS domain); 1 runs them one by one. Three on two CPUs: much of the
# time is spent waiting for processes, discovery and lockstep cycles (docs/performance.md).
TEST_WORKERS ?= 3
test: setup
	@$(IN_ENV) status=0; \
	COLCON_FEATURE_FLAGS=drop_test_deps colcon test --parallel-workers $(TEST_WORKERS) \
		--return-code-on-test-failure --event-handlers console_cohesion+ summary+ \
		|| status=1; \
	python -m pytest test $(if $(filter-out 1,$(TEST_WORKERS)),-n $(TEST_WORKERS) --dist loadfile) \
		--junit-xml=build/cross_package_tests/pytest.xml || status=1; \
	colcon test-result --all || status=1; \
	exit $$status

# Not part of `make test`: a benchmark prints figures (out/bench/loop.json, loop.png).
# LINK="dds fri_udp": one system run per link, their figures side by side.
DURATION ?= 60
bench: setup
	@$(IN_ENV) python -m tools.bench --duration $(DURATION) --link $(LINK)

lint: setup
	@$(IN_ENV) ruff check .

lock:
	@$(PYTHON) tools/make_lock.py

clean:
	rm -rf build install log out
