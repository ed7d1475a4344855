# The README's commands. Each target installs what it needs first, so that on a
# fresh machine with Python 3.11 and make, `make test` is the whole set-up.
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: install demo test test-fast bench soak clean

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "need $(PYTHON)"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	$(PY) -m reentry.warm
	@touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	@mkdir -p out
	$(VENV)/bin/reentry run etkin-glider-earth --clock lockstep --rate-hz 10 --pilot autopilot \
		--mcap out/demo.mcap --rrd out/demo.rrd
	@echo
	@echo "flight log:  out/demo.mcap  (Foxglove: open the file; a Map panel shows foxglove/vehicle)"
	@echo "Rerun:       out/demo.rrd   (rerun out/demo.rrd, or .venv/bin/rerun --serve-web out/demo.rrd)"
	@echo "inspect:     .venv/bin/rerun mcap info out/demo.mcap"

test: $(STAMP)
	$(PY) -m pytest -q

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not system"

bench: $(STAMP)
	$(PY) -m bench

soak: $(STAMP)
	@mkdir -p out/soak
	$(VENV)/bin/reentry soak --scenario earth-deorbit-glider --seconds 1800 --rate-hz 100 \
		--out out/soak --png out/soak/memory.png

clean:
	rm -rf $(VENV) out .pytest_cache
