# pitl — `make demo`, `make test`, `make lint`, `make bench`. Each creates .venv and installs on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test test-noext lint bench demo mutate clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

$(STAMP): pyproject.toml setup.py sim/engine/_fastloop.pyx sim/logs/_mcap_chunk.pyx | $(BIN)/python
	$(BIN)/python -m pip install -e '.[test,dev]'
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest

test-noext: $(STAMP)
	.ci/noext

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python bench/run_all.py

# mutation testing of one shard (pyproject's [tool.pitl.mutate.shards]; not in CI): make mutate PKG=pilots
# [ONLY=pilots/delays.py]; results and mutmut's cache in build/mutate/$(PKG)/ (docs/testing.md)
PKG ?= pilots
mutate: $(STAMP)
	nice -n 19 $(BIN)/python tools/mutate.py $(PKG) $(if $(ONLY),--only $(ONLY))

demo: $(STAMP)
	$(BIN)/pitl demo --out demo

clean:
	rm -rf $(VENV) build *.egg-info
