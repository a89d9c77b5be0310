# Two commands do everything on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.olistvrp-setup
export OLISTVRP_DATA ?= $(abspath ../shared/data)

.PHONY: setup test demo clean-demo

setup: $(STAMP)

# Re-run only when the project's dependencies change; torch first so that the
# pinned CPU build on disk is used and nothing asks for a CUDA build.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q torch==2.13.0
	$(BIN)/python -m pip install -q -e '.[all,test]'
	$(BIN)/olistvrp osrm install
	touch $(STAMP)

test: setup
	$(BIN)/python -m pytest -q

demo: setup
	$(BIN)/olistvrp demo --out reports/
