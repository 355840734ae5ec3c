# The two commands of the README: `make demo` and `make test`.
# Both create .venv on first use (Python 3.11 and make are all they need) and
# reuse it afterwards; the stamp is redone when the package metadata changes.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.robot-memory-installed

.PHONY: demo test bench clean

$(STAMP): setup.cfg pyproject.toml tools/install_pracmln.sh
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade 'pip>=23' 'setuptools>=70.1,<81' wheel
	$(BIN)/python -m pip install -q -e '.[test]'
	bash tools/install_pracmln.sh $(VENV)
	$(BIN)/python -c "import pracmln_fastexact; print('pracmln 1.2.4 and robot-memory are ready')"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m robot_memory_cli.demo
	$(BIN)/robot-memory sim run --out out/sim-demo --train 3 --test 1 --quiet

test: $(STAMP)
	bash tools/ensure_xvfb.sh
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/fastexact_vs_enumeration.py

clean:
	rm -rf $(VENV)
