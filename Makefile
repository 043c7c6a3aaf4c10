# The two set-up commands of the README: `make run` and `make test` (each creates .venv if missing).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
LINT_PATHS := lfd tests benchmarks plugins examples

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e ".[dev]"
	touch $(STAMP)

.PHONY: install run lint test test-fast bench
install: $(STAMP)

run: $(STAMP)            ## the whole paper on the synthetic world: make run ARGS="regressor=promp"
	$(BIN)/lfd $(ARGS)

lint: $(STAMP)           ## ruff's lint rules and its format (pyproject.toml [tool.ruff]); CI runs it before the tests
	$(BIN)/ruff check $(LINT_PATHS)
	$(BIN)/ruff format --check $(LINT_PATHS)

test: $(STAMP)           ## the full suite, slow tests included (what CI runs)
	$(BIN)/python -m pytest -n 2 $(ARGS)

test-fast: $(STAMP)
	$(BIN)/python -m pytest -n 2 -m "not slow" $(ARGS)

bench: $(STAMP)          ## benchmarks beside their peers; rewrites BENCHMARKS.md
	$(BIN)/python -m benchmarks.run $(ARGS)
