# The two commands of the README: `make run` and `make test`. Both set up first (idempotent).
SHELL := /bin/bash
ENV := source ros2_ws/env.sh &&
BENCH ?= sim
ARGS ?=

.PHONY: setup run test lint bench
setup:
	@bash scripts/setup.sh

run: setup
	@$(ENV) python scripts/airhockey_match.py $(ARGS)

test: setup
	@$(ENV) python -m pytest -q tests $(ARGS)

lint: setup
	@$(ENV) ruff check . && ruff format --check .

bench: setup
	@$(ENV) python benchmarks/bench_$(BENCH).py $(ARGS)
