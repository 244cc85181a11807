# Every target creates the virtual environment when it is missing (see README: `make run`, `make test`).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PIP_FLAGS ?= -q

.PHONY: run test test-all bench lint format clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install $(PIP_FLAGS) --upgrade pip
	$(BIN)/python -m pip install $(PIP_FLAGS) -c constraints.txt -e '.[rl,test,dev]'
	touch $(STAMP)

## run: the main job on its built-in default scenario (writes out/demo/)
run: $(STAMP)
	$(BIN)/relopush demo

## test: the fast test suite (what CI runs)
test: $(STAMP)
	$(BIN)/python -m pytest

## test-all: every test, slow ones included
test-all: $(STAMP)
	$(BIN)/python -m pytest -m ''

## bench: the speed benchmarks recorded in BENCHMARKS.md
bench: $(STAMP)
	$(BIN)/relopush microbench dubins --pairs 100000

## lint: ruff and mypy
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

clean:
	rm -rf $(VENV) out .pytest_cache .mypy_cache .ruff_cache *.egg-info
