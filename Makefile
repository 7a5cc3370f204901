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

# The installs are stamp files in the venv: pip runs again only when pyproject.toml or
# constraints.txt changed since (or the venv is new), not on every target (it printed 80 lines
# of "Requirement already satisfied" each time). The editable install follows the source tree
# by itself; `make install-test` after `make install` adds the test extra.
INSTALLED := $(VENV)/.installed
INSTALLED_TEST := $(VENV)/.installed-test
INSTALLED_DOCS := $(VENV)/.installed-docs

.PHONY: install install-test install-docs demo test lint docs docs-notebooks docs-figures notebooks benchmarks mutation dist clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -c constraints.txt --upgrade pip

$(INSTALLED): pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) --quiet -e .
	touch $@

$(INSTALLED_TEST): pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) --quiet -e ".[test]"
	touch $@ $(INSTALLED)

install: $(INSTALLED)

install-test: $(INSTALLED_TEST)

# The sdist and the wheel (from the sdist) into $(OUT)/dist, built with the pinned setuptools of
# the test extra (no isolated build environment to download).
dist: install-test
	$(BIN)/python -m build --no-isolation --outdir $(OUT)/dist .

$(INSTALLED_DOCS): pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) --quiet -e ".[docs]"
	touch $@ $(INSTALLED)

install-docs: $(INSTALLED_DOCS)

# The demo writes its plots, data and the 1-DoF HTML replay (--html: Meshcat's web server runs on
# localhost while the replay is written; `python -m diagrams demo` without --html starts none).
demo: install
	MPLBACKEND=Agg $(BIN)/python -m diagrams demo --out $(OUT) --html

lint: install-test
	$(BIN)/ruff check .
	$(BIN)/python -m mypy

test: lint
	$(BIN)/python -m pytest -q -n auto --dist loadgroup --no-loadscope-reorder

# The documentation site (docs/, Sphinx): out/docs/html/index.html. Offline; warnings are errors.
# The figures it shows are committed PNGs; `make docs-figures` makes them again from the CLI.
docs: install-docs
	DRAKE_ALLOW_NETWORK=none MPLBACKEND=Agg $(BIN)/python -m sphinx -W --keep-going -q -b html \
		-d $(OUT)/docs/doctrees docs $(OUT)/docs/html
	@echo "documentation: $(OUT)/docs/html/index.html"

# The site with the notebooks' outputs: executes the notebooks into $(OUT)/notebooks (minutes)
# and renders their pages from those copies (`make docs` shows their source only).
docs-notebooks: install-docs notebooks
	DRAKE_ALLOW_NETWORK=none MPLBACKEND=Agg DOCS_NOTEBOOKS_EXECUTED=$(abspath $(OUT))/notebooks \
		$(BIN)/python -m sphinx -W --keep-going -q -E -b html -d $(OUT)/docs/doctrees docs $(OUT)/docs/html
	@echo "documentation with the notebooks' outputs: $(OUT)/docs/html/index.html"

docs-figures: install
	$(BIN)/python docs/make_figures.py

notebooks: install-test
	MPLBACKEND=Agg $(BIN)/python notebooks/execute.py --out $(OUT)/notebooks

# Mutation testing (docs/architecture.md, Sec. 6), not part of `make test`: mutmut mutates the
# modules of [tool.mutmut] in pyproject.toml one at a time (one process: CPU heavy) and runs on
# each mutant the tests of its own test file that execute the mutated function; prints the kill
# rate per module and the survivors (`$(BIN)/mutmut show NAME` shows one).
MUTATED := systems.catching.estimator systems.catching.zeno systems.elastic.hand_stiffness systems.dribbling.exact_flow

mutation: install-test
	$(PIP) --quiet -e ".[test,dev]"
	rm -rf mutants
	for m in $(MUTATED); do \
		DRAKE_ALLOW_NETWORK=none MPLBACKEND=Agg $(BIN)/mutmut run --max-children 1 "$$m.*" > /dev/null || exit 1; \
	done
	$(BIN)/mutmut results --all true | awk -F': ' 'NF == 2 { m = $$1; gsub(/ /, "", m); sub(/\.x(_|[^a-zA-Z0-9_.]).*/, "", m); \
		n[m]++; k[m] += ($$2 == "killed") } END { for (m in n) printf "%s: %d killed of %d mutants\n", m, k[m], n[m] }'
	$(BIN)/mutmut results

# Every benchmark script (docs/benchmarks.md) in turn, one process each: each prints its figures and
# writes them to $(OUT)/benchmarks/<script>.json; then the figure $(OUT)/benchmarks/benchmarks.png
# and the page $(OUT)/benchmarks/benchmarks.md from those records. (The docs' reference figures are
# the committed benchmarks/results/*.json: copy new records there and run benchmarks/report.py.)
BENCHMARKS := dribbling_1dof esp catching catching_latency dribbling_arm dribbling_arm_spread \
	dribbling_elastic_arm arm_catch_planner catching_arm3d

benchmarks: install
	for b in $(BENCHMARKS); do echo "== benchmarks/$$b.py"; \
		MPLBACKEND=Agg $(BIN)/python benchmarks/$$b.py --out $(OUT)/benchmarks || exit 1; done
	MPLBACKEND=Agg $(BIN)/python benchmarks/report.py --results $(OUT)/benchmarks --out $(OUT)/benchmarks

clean:
	rm -rf $(OUT) .pytest_cache mutants
