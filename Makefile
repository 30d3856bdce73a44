# The two commands: `make run` and `make test`. Both create the virtual environment when it is missing,
# and then compile the planner's numba kernels into numba's cache, so that tests and the demo start warm.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test lint format lock screenshot clean

# Every dependency is pinned by the lock file, constraints.txt (`make lock` makes it anew from pyproject.toml).
$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e '.[test]'
	$(VENV)/bin/towerpatrol warmup
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/towerpatrol run

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

# the twenty slowest tests are listed at the end, so that a slow one shows
test: lint
	$(VENV)/bin/pytest --durations=20

format: $(STAMP)
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

# the lock file: the newest releases that satisfy pyproject.toml (with the test extra), pinned
lock: $(STAMP)
	$(PY) -m pip install -q pip-tools
	$(VENV)/bin/pip-compile -q --extra test --strip-extras --no-emit-index-url --no-emit-find-links \
		--output-file constraints.txt pyproject.toml

# the README's picture, docs/dashboard.png, taken from the demo in headless Chromium
screenshot: $(STAMP)
	$(PY) docs/screenshot.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
