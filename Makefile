# Two commands set everything up: `make demo` and `make test`. Both create .venv when missing.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
CLI := $(VENV)/bin/waypoint-vln
STAMP := $(VENV)/.installed-stamp
DEMO_DIR ?= demo_out

.PHONY: demo test test-slow bench lint chromium clean

$(STAMP): pyproject.toml requirements.lock
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements.lock
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	@touch $(STAMP)

# Headless Chromium for the HTML report test (Debian package).
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  echo "installing Debian chromium for the report rendering test"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
	  || echo "warning: could not install chromium; the report rendering test will fail"; }

test: $(STAMP) chromium
	$(PY) -m pytest -q -m "not slow"

test-slow: $(STAMP) chromium
	$(PY) -m pytest -q -m slow

demo: $(STAMP)
	$(PY) -m waypoint_vln.demo --out $(DEMO_DIR)

bench: $(STAMP)
	$(CLI) bench all --json-dir bench_results

lint: $(STAMP)
	$(VENV)/bin/ruff check waypoint_vln tests

clean:
	rm -rf $(VENV) $(DEMO_DIR) bench_results
