# Two entry points for a fresh machine with Python 3.11: `make demo` and `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
# What `make test` runs before pytest: `lint` (ruff, mypy, import contracts); `make test TEST_FIRST=`
# runs pytest alone.
TEST_FIRST ?= lint

.PHONY: demo test lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml setup.py constraints.txt | $(BIN)/python
	$(BIN)/python -m pip install --quiet -c constraints.txt -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml setup.py constraints.txt $(VENV)/.installed
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[test]'
	touch $@

demo: $(VENV)/.installed
	$(BIN)/covert-sumo run

test: $(VENV)/.installed-test $(TEST_FIRST)
	$(BIN)/python -m pytest

# ruff (style, imports, bugbear, numpydoc docstrings), mypy (strict on the numerical core) and
# the import contracts (layers core < results < sim < batch < studies/export < cli); all three
# run and report before the target fails. Configuration: pyproject.toml.
lint: $(VENV)/.installed-test
	@status=0; \
	echo "ruff check covert_sumo tests setup.py"; $(BIN)/ruff check covert_sumo tests setup.py || status=1; \
	echo "mypy"; $(BIN)/mypy || status=1; \
	echo "lint-imports"; $(BIN)/lint-imports --no-cache || status=1; \
	exit $$status

bench: $(VENV)/.installed
	$(BIN)/covert-sumo bench

clean:
	rm -rf $(VENV) build *.egg-info
