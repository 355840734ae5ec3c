# The two commands of the README: `make demo` and `make test`.
# Both create .venv on first use (Python 3.11 and make are all they need) and
# reuse it afterwards; the stamp is redone when the package metadata changes.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.robot-memory-installed
PACKAGES := pracmln_fastexact memory_builder queries sim_eval robot_memory_cli

.PHONY: demo test lint fast bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade 'pip>=23' 'setuptools>=77,<81' wheel
	$(BIN)/python -m pip install -q -e '.[sim,service,fleet,test]'
	$(BIN)/robot-memory install-pracmln
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m robot_memory_cli.demo
	$(BIN)/robot-memory sim run --out out/sim-demo --train 3 --test 1 --estimate 2 --seeds 2 --quiet

# style first (seconds), then the whole suite, doctests included, on every core (pytest-xdist)
test: $(STAMP) lint
	bash tools/ensure_xvfb.sh
	$(BIN)/python -m pytest -q -n auto --dist loadgroup --durations=15

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

# what a developer runs between changes: everything but the tests marked slow
fast: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --dist loadgroup -m "not slow"

bench: $(STAMP)
	$(BIN)/python benchmarks/fastexact_vs_enumeration.py

clean:
	rm -rf $(VENV)
