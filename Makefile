# Two commands do everything on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.olistvrp-setup
# Real data: the folder named by $OLISTVRP_DATA (with olist/, osm/, cvrplib/), passed
# on from the environment (CI sets it); without it the commands use tables
# fetched by `olistvrp fetch` or the sample embedded in the package
# (olistvrp/sample_data), saying which.

.PHONY: setup browser lint test docs demo clean-demo

setup: $(STAMP)

# Re-run only when the project's dependencies change; torch first so that the
# pinned CPU build on disk is used and nothing asks for a CUDA build.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q torch==2.13.0
	$(BIN)/python -m pip install -q -e '.[all,test,docs,lint]'
	$(BIN)/olistvrp osrm install
	$(MAKE) --no-print-directory browser
	touch $(STAMP)

# The HTML report's test drives a headless Chromium, which pip cannot install:
# Debian's package, only when no chromium is on PATH (the test skips, saying so,
# where it cannot be had).
browser:
	@command -v chromium >/dev/null || command -v chromium-browser >/dev/null || \
	  { command -v apt-get >/dev/null && apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; } || \
	  echo "chromium could not be installed: the HTML report's browser test will skip"

# The docs site in strict mode: a broken link or an API name that does not resolve fails.
docs: setup
	$(BIN)/mkdocs build --strict --quiet --site-dir site

# The ruff rule set and the type checker, both configured in pyproject.toml; before the tests, so a
# lint failure is the first thing a run says.
lint: setup
	$(BIN)/ruff check olistvrp tests
	$(BIN)/mypy

test: setup lint docs
	$(BIN)/python -m pytest -q

demo: setup
	$(BIN)/olistvrp demo --out reports/
