# pcnav: `make run` (short reproduction of the paper with figures), `make test`;
# `make docs` builds the documentation site (mkdocs build --strict, into site/).
# The first of python3.11, python3.10, python3 that runs and is >= 3.10 (PyBullet has
# binary wheels for 3.10 and 3.11); override with make PYTHON=/path/to/python.
PYTHON ?= $(firstword $(foreach p,python3.11 python3.10 python3,$(shell $(p) -c \
	'import sys; print("yes" if sys.version_info >= (3, 10) else "")' 2>/dev/null | grep -q yes \
	&& echo $(p))))
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
DOCS_STAMP := $(VENV)/.docs-installed

.PHONY: run test test-numpy1 docs bench lint clean

$(STAMP): pyproject.toml
	@test -x $(PY) || test -n "$(PYTHON)" || { echo "pcnav needs Python >= 3.10 and none of"\
	  "python3.11, python3.10, python3 is one: install Python 3.11 or 3.10 (e.g. with pyenv"\
	  "or your system's packages), or name one: make PYTHON=/path/to/python3.11"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/pcnav run experiments/table1.toml --trials 5 --out results/table1

test: $(STAMP)
	$(PY) -m pytest

# The suite once more on numpy 1.26, the oldest numpy pyproject.toml allows (.ci/run),
# in a virtual environment of its own.
NUMPY1 := .venv-numpy1
test-numpy1: $(STAMP)
	test -x $(NUMPY1)/bin/python || $(PY) -m venv $(NUMPY1)
	$(NUMPY1)/bin/python -m pip install --quiet --upgrade pip
	$(NUMPY1)/bin/python -m pip install --quiet -e '.[test]' 'numpy==1.26.*'
	$(NUMPY1)/bin/python -m pytest

$(DOCS_STAMP): $(STAMP) pyproject.toml
	$(PY) -m pip install --quiet -e '.[docs]'
	touch $(DOCS_STAMP)

# Strict: a broken link, a missing page or reference, or any warning fails the build.
docs: $(DOCS_STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

bench: $(STAMP)
	$(PY) benchmarks/replay.py
	$(PY) benchmarks/replay_strategies.py
	$(PY) benchmarks/sim.py
	$(PY) benchmarks/online.py
	$(PY) benchmarks/scale.py
	$(PY) benchmarks/sweep.py
	$(PY) benchmarks/planner.py

lint: $(STAMP)
	$(VENV)/bin/ruff check pcnav tests benchmarks tools
	$(PY) tools/line_limit.py
	$(VENV)/bin/lint-imports

clean:
	rm -rf $(VENV) $(NUMPY1) results site
