# The same checks locally and in CI: lint, format check, type check, tests.
PY ?= python

.PHONY: install test lint typecheck pytest bench

install:
	$(PY) -m pip install "torch==2.13.0" -e ".[dev]"

lint:
	$(PY) -m ruff check occgrid_env agents tests scripts
	$(PY) -m ruff format --check occgrid_env agents tests scripts

typecheck:
	$(PY) -m mypy

pytest:
	$(PY) -m pytest -q

test: lint typecheck pytest

bench:
	$(PY) scripts/bench_env.py
