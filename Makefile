# The README's two commands: `make demo` and `make test`.
# Both create (or reuse) the virtual environment $(VENV) and install the project into it, with the
# versions of constraints.txt (the ones the test suite was run with): pip itself first (the pinned
# pip, which has --build-constraint), then the project, whose isolated build environment gets the
# pinned build backend (setuptools) through --build-constraint (a plain -c does not reach it).
PYTHON ?= python3
VENV ?= .venv
OUT ?= out
BIN := $(VENV)/bin
PIP := $(BIN)/python -m pip install -c constraints.txt --build-constraint constraints.txt

.PHONY: install install-test demo test lint notebooks benchmarks clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -c constraints.txt --upgrade pip

install: $(BIN)/python
	$(PIP) -e .

install-test: $(BIN)/python
	$(PIP) -e ".[test]"

demo: install
	MPLBACKEND=Agg $(BIN)/python -m diagrams demo --out $(OUT)

lint: install-test
	$(BIN)/ruff check .

test: lint
	$(BIN)/python -m pytest -q -n auto

notebooks: install-test
	MPLBACKEND=Agg $(BIN)/python notebooks/execute.py --out $(OUT)/notebooks

benchmarks: install
	for b in benchmarks/*.py; do echo "== $$b"; MPLBACKEND=Agg $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(OUT) .pytest_cache
