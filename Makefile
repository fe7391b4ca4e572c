# Two commands set everything up on a fresh machine:
#   make demo   plans the paper's Task 1 on the Denso VS-6556
#   make test   runs the test suite
# and, on the same set-up:
#   make lint   ruff and mypy
#   make docs   the API reference (Sphinx, from the docstrings, every reference resolved) in docs/_build/html
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
LINT_PATHS := vfplan_pin tests benchmarks examples

.PHONY: demo test lint docs bench clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,plot,lint,docs,dist]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/vfplan plan scenarios/paper_task1.yaml

test: $(STAMP)
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check $(LINT_PATHS)
	$(VENV)/bin/mypy

docs: $(STAMP)
	rm -rf docs/api/_autosummary
	$(VENV)/bin/sphinx-build -n -W --keep-going -q -b html docs/api docs/_build/html

bench: $(STAMP)
	$(PY) benchmarks/iteration_cost.py

clean:
	rm -rf $(VENV) results .pytest_cache docs/_build docs/api/_autosummary
