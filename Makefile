# pcnav: `make run` (short reproduction of the paper with figures), `make test`.
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test bench lint clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/pcnav run experiments/table1.toml --trials 5 --out results/table1

test: $(STAMP)
	$(PY) -m pytest

bench: $(STAMP)
	$(PY) benchmarks/replay.py
	$(PY) benchmarks/replay_strategies.py
	$(PY) benchmarks/sim.py
	$(PY) benchmarks/online.py
	$(PY) benchmarks/scale.py
	$(PY) benchmarks/sweep.py

lint: $(STAMP)
	$(VENV)/bin/ruff check pcnav tests benchmarks

clean:
	rm -rf $(VENV) results
