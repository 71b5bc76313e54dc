# Two commands for a newcomer: `make demo` and `make test`. Both create .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OUT ?= results/demo

.PHONY: demo test bench bench-pathfollow bench-geolocation bench-jsbsim clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[all]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/fwguide run examples/default.toml --out $(DEMO_OUT)
	@echo "Demo results are in $(abspath $(DEMO_OUT))/ (metrics.json, trajectory.parquet, trajectory.png)"

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2

bench: $(STAMP)
	$(BIN)/python benchmarks/engine.py

bench-pathfollow: $(STAMP)
	$(BIN)/python benchmarks/pathfollow.py --out docs/results/pathfollow.md

bench-jsbsim: $(STAMP)
	$(BIN)/python benchmarks/jsbsim.py --out docs/results/jsbsim.md

bench-geolocation: $(STAMP)
	$(BIN)/python benchmarks/geolocation.py --out docs/results/geolocation.md

clean:
	rm -rf $(VENV) results .pytest_cache .hypothesis
