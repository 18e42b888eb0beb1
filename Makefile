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

# The main job on the built-in benchmark: generate `tiny`, train a small WPN by imitation learning,
# evaluate it and the shortest-path oracle on val_unseen, print the table, write the HTML report.
demo: $(STAMP)
	rm -rf $(DEMO_DIR)
	$(CLI) data generate --profile tiny --out $(DEMO_DIR)/data
	$(CLI) scene show $(DEMO_DIR)/data/scenes/procgen/$$(ls $(DEMO_DIR)/data/scenes/procgen | head -n 1)/$$(ls $(DEMO_DIR)/data/scenes/procgen | head -n 1).glb --out $(DEMO_DIR)/house.png
	$(CLI) train --config demo --set data_dir=$(DEMO_DIR)/data --set out_dir=$(DEMO_DIR)/train
	$(CLI) eval --agent oracle-cn --data $(DEMO_DIR)/data --split val_unseen --workers 2 --out $(DEMO_DIR)/eval/oracle-cn
	$(CLI) eval --checkpoint $(DEMO_DIR)/train/best.pt --navigator cn --data $(DEMO_DIR)/data --split val_unseen --workers 2 --out $(DEMO_DIR)/eval/wpn-dc --report
	$(CLI) eval --compare $(DEMO_DIR)/eval/oracle-cn $(DEMO_DIR)/eval/wpn-dc
	@echo "report: $(DEMO_DIR)/eval/wpn-dc/report/index.html   house picture: $(DEMO_DIR)/house.png"

bench: $(STAMP)
	$(CLI) bench all --json-dir bench_results

lint: $(STAMP)
	$(VENV)/bin/ruff check waypoint_vln tests examples

clean:
	rm -rf $(VENV) $(DEMO_DIR) bench_results
