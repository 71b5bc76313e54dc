# Two commands for a newcomer: `make demo` and `make test`. Both create .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OUT ?= results/demo

.PHONY: demo test docs bench bench-tracking bench-sweep bench-pathfollow bench-geolocation bench-jsbsim bench-capture bench-manoeuvres bench-airspeed bench-laws bench-missions bench-flight-logs reproduce clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[all]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/fwguide run examples/track_convoy_capture.toml --out $(DEMO_OUT)/tracking
	$(BIN)/fwguide reproduce --quick --out $(DEMO_OUT)/report
	@echo "Demo results:"
	@echo "  tracking run (auto mode, camera in the loop, capture from 8 R_d ahead of a 15 m/s car): $(abspath $(DEMO_OUT))/tracking/ (metrics.json, trajectory.parquet, trajectory.png)"
	@echo "  thesis claims C1-C12, quick report:                                  $(abspath $(DEMO_OUT))/report/report.html and claims.json"

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2

docs: $(STAMP)
	$(BIN)/mkdocs build --strict
	@echo "Docs site: $(abspath site)/index.html"

bench: $(STAMP)
	$(BIN)/python benchmarks/engine.py --out docs/results/engine.md

bench-tracking: $(STAMP)
	$(BIN)/python benchmarks/tracking_engine.py --out docs/results/tracking_engine.md

bench-sweep: $(STAMP)
	$(BIN)/python benchmarks/sweep.py --out docs/results/sweep.md

bench-flight-logs: $(STAMP)
	$(BIN)/python benchmarks/flight_logs.py --out docs/results/flight-logs.md

reproduce: $(STAMP)
	$(BIN)/fwguide reproduce --out results/reproduce

bench-pathfollow: $(STAMP)
	$(BIN)/python benchmarks/pathfollow.py --out docs/results/pathfollow.md

bench-capture: $(STAMP)
	$(BIN)/python benchmarks/tracking_capture.py --out docs/results/tracking_capture.md

bench-manoeuvres: $(STAMP)
	$(BIN)/python benchmarks/tracking_manoeuvres.py --out docs/results/tracking_manoeuvres.md

bench-laws: $(STAMP)
	$(BIN)/python benchmarks/tracking_laws.py --out docs/results/tracking_laws.md

bench-airspeed: $(STAMP)
	$(BIN)/python benchmarks/tracking_airspeed.py --out docs/results/tracking_airspeed.md

bench-missions: $(STAMP)
	$(BIN)/python benchmarks/missions.py --out docs/results/missions.md

bench-jsbsim: $(STAMP)
	$(BIN)/python benchmarks/jsbsim.py --out docs/results/jsbsim.md

bench-geolocation: $(STAMP)
	$(BIN)/python benchmarks/geolocation.py --out docs/results/geolocation.md

# The numba caches go too: numba keys a cached kernel by its own file only, so a changed row
# constant in fwguide/compiled.py leaves other files' kernels stale in a checkout (an installed
# release rewrites every file).
clean:
	rm -rf $(VENV) results .pytest_cache .hypothesis
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete
