# panav developer commands. `make demo` and `make test` create the venv when it is missing.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
DOCS_STAMP := $(VENV)/.installed-docs
PYTEST_WORKERS ?= 2

.PHONY: venv demo test test-slow test-all lint docs docs-serve bench clean browser readme-tables

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,bench]'
	$(PY) -m panav._warm
	touch $(STAMP)

$(DOCS_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[docs]'
	touch $(DOCS_STAMP)

demo: $(STAMP)
	$(PY) -m panav.demo ./panav-demo

# PYTHONDONTWRITEBYTECODE= : the tests' rewritten asserts and panav's bytecode are cached between runs even on a
# machine that sets it (it costs each worker and each subprocess ~2.5 s of compiling).
test: $(STAMP)  # the default suite: offline, seeded, in parallel (one compute thread per worker); slow tests excluded
	PYTHONDONTWRITEBYTECODE= NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist worksteal

test-slow: $(STAMP)  # Ray and real-timeout tests
	$(PY) -m pytest -q -m slow

test-all: test test-slow lint docs

lint: $(STAMP)  # the import layers (pyproject.toml [tool.importlinter])
	$(VENV)/bin/lint-imports

docs: $(DOCS_STAMP)  # the docs site into site/ (CLI and benchmark pages generated)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict --quiet

docs-serve: $(DOCS_STAMP)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs serve

bench: $(STAMP)
	$(PY) benchmarks/run.py
	$(PY) benchmarks/readme_tables.py

readme-tables: $(STAMP)  # copy the README's benchmark tables from benchmarks/results.json
	$(PY) benchmarks/readme_tables.py

browser:  # Debian's chromium for the browser tests (.ci/run does this when it is missing; needs root)
	command -v chromium >/dev/null || (apt-get update -qq && apt-get install -y -qq chromium)

clean:
	rm -rf $(VENV) panav-demo .pytest_cache build site src/*.egg-info
