# The whole set-up on a fresh machine with Python 3.11 and make.
PY ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEVSTAMP := $(VENV)/.installed-dev

.PHONY: demo test bench clean

$(BIN)/python:
	@test -n "$(PY)" || { echo "error: no python3.11 or python3 found; install Python 3.11" >&2; exit 2; }
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	bash scripts/system-libs.sh
	$(BIN)/python -m pip install -q -e '.[all]'
	@touch $@

$(DEVSTAMP): $(BIN)/python pyproject.toml
	bash scripts/system-libs.sh
	$(BIN)/python -m pip install -q -e '.[all,dev]'
	@touch $(STAMP) $@

demo: $(STAMP)
	$(BIN)/motiontree demo

test: $(DEVSTAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy src
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/motiontree bench

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info
