# Drill-string vibration pipeline. `make` alone lists the targets.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# The compiled kernels inline every model module: any edit there compiles them again.
KERNELS := $(VENV)/.kernels
MODEL_SOURCES := $(shell find pipeline/model -name '*.py' 2>/dev/null)
NAME ?= smoke
JOBS ?= 2
# pytest processes: the suite is mostly one-core physics, so two halve make test's time.
TEST_JOBS ?= 2
SQL ?= SELECT status, count(*) AS runs FROM runs GROUP BY status
# Passed through the environment, so quotes in it (dotted column names) reach the query intact.
export SQL

.DEFAULT_GOAL := help
.PHONY: help venv test test-fast check paper study report query bench clean

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-9s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

$(KERNELS): $(STAMP) $(MODEL_SOURCES)
	$(PY) -m pipeline.model.fast  # compile the kernels now, not in the first study
	touch $(KERNELS)

venv: $(KERNELS)  ## create .venv, install the package (editable, dev extras), compile kernels

test: $(KERNELS)  ## run the whole test suite (what CI runs)
	$(PY) -m pytest -q -n $(TEST_JOBS) --dist loadgroup

test-fast: $(KERNELS)  ## the suite without the slow end-to-end tests (a quick loop)
	$(PY) -m pytest -q -n $(TEST_JOBS) --dist loadgroup -m "not slow"

check: $(STAMP)  ## ruff (lint and format) and mypy
	$(PY) -m ruff check pipeline tests bench
	$(PY) -m ruff format --check pipeline tests bench
	$(PY) -m mypy pipeline

paper: $(KERNELS)  ## the reference study's three experiments -> results/paper/
	$(PY) -m pipeline paper --out results/paper

study: $(KERNELS)  ## run studies/$(NAME).yaml and build its report
	$(PY) -m pipeline study $(NAME) --jobs $(JOBS) --no-headline
	$(PY) -m pipeline report $(NAME)

report: $(KERNELS)  ## build results/$(NAME)/report.html and report.pdf
	$(PY) -m pipeline report $(NAME)

query: $(KERNELS)  ## SQL over a study's tables: make query NAME=freq_sweep SQL='...'
	$(PY) -m pipeline query $(NAME) "$$SQL"

bench: $(KERNELS)  ## benchmarks -> bench/results/*.json
	$(PY) -m bench

clean:  ## remove the virtual environment and caches
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
