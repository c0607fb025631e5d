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
	@$(PYTHON) harness/setup_env.py --venv $(VENV)

demo: setup
	@$(IN_ENV) python -m harness.demo

test: setup
	@$(IN_ENV) python -m pytest

lint: setup
	@$(IN_ENV) ruff check .

lock:
	@$(PYTHON) harness/make_lock.py

clean:
	rm -rf build install log out
