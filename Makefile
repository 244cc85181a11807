# Every target creates the virtual environment when it is missing (see README: `make run`, `make test`; docs/getting-started.rst).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PIP_FLAGS ?= -q

.PHONY: run test test-all docs bench bench-planners bench-learned lint format clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install $(PIP_FLAGS) --upgrade pip
	$(BIN)/python -m pip install $(PIP_FLAGS) -c constraints.txt -e '.[rl,test,dev,docs,ray,rllib]'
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

## docs: the documentation site, docs/_build/html/index.html (Sphinx; every page read afresh, any warning fails)
docs: $(STAMP)
	$(BIN)/sphinx-build -E -W --keep-going -q -b html docs docs/_build/html
	@echo "docs: open docs/_build/html/index.html"

## bench: the micro-benchmarks recorded in BENCHMARKS.md (a few minutes; PUSHT_PYTHON=path/to/python of an
## environment with gym-pusht adds it to the env benchmark; the planner and execution
## benchmarks are longer: see `make bench-planners` and BENCHMARKS.md)
bench: $(STAMP)
	$(BIN)/relopush microbench dubins --pairs 100000
	$(BIN)/relopush microbench transit --instances 20 --queries-per-instance 10
	$(BIN)/relopush microbench env --boxes 1,8,13 --steps 2000 $(if $(PUSHT_PYTHON),--pusht-python $(PUSHT_PYTHON))

## bench-planners: ReloPush-BOSS on every published BOSS instance, and all six planners on the first 20 of every
## family with the same 120 s budget, as in BENCHMARKS.md (hours on 2 cores; resumable: rerun to continue)
FAMILIES := boss-8 boss-10 boss-12 boss-13 icra-2 icra-3 icra-4 icra-5 icra-6 icra-8
PLANNERS := boss,relopush,relopush-b,relopush-bo,mp-only,plrs-push
bench-planners: $(STAMP)
	$(BIN)/relopush bench --suite boss-8 boss-10 boss-12 boss-13 --planners boss --jobs 2 --out out/bench-boss
	$(BIN)/relopush bench --suite $(FAMILIES) --limit 20 --planners $(PLANNERS) --jobs 2 --out out/bench-six

## bench-learned: boss vs boss-lazy vs boss-learned (the shipped scorer) as in BENCHMARKS.md "Learned scoring"
## (about an hour on 2 cores; resumable)
bench-learned: $(STAMP)
	$(BIN)/relopush bench --suite boss-8 boss-10 boss-12 boss-13 --limit 20 --planners boss,boss-lazy,boss-learned \
		--jobs 2 --out out/bench-learned
	$(BIN)/relopush bench --suite gen-eval-6 gen-eval-10 gen-eval-14 gen-eval-20 --limit 10 \
		--planners boss,boss-lazy,boss-learned --jobs 2 --out out/bench-learned

## lint: ruff and mypy (the packages, and the docs' Sphinx extension)
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/mypy docs/conf.py docs/_ext

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

clean:
	rm -rf $(VENV) out docs/_build .pytest_cache .mypy_cache .ruff_cache *.egg-info
