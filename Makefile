# The README's two commands: `make demo` and `make test`.
# Both create (or reuse) the virtual environment $(VENV) and install the project into it.
PYTHON ?= python3
VENV ?= .venv
OUT ?= out
BIN := $(VENV)/bin

.PHONY: install install-test demo test benchmarks clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

install: $(BIN)/python
	$(BIN)/python -m pip install -e .

install-test: $(BIN)/python
	$(BIN)/python -m pip install -e ".[test]"

demo: install
	MPLBACKEND=Agg $(BIN)/python -m diagrams demo --out $(OUT)

test: install-test
	$(BIN)/python -m pytest -q

benchmarks: install
	for b in benchmarks/*.py; do echo "== $$b"; MPLBACKEND=Agg $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(OUT) .pytest_cache
