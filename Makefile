# One entry point for set-up and work. `make test` and `make book` create .venv on demand.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
QUICK ?=
PYTEST_ARGS ?=

NODE_STAMP := node_modules/.installed

# the NLP's derivatives compiled by gcc once, kept with the clone's other caches (legmodel/compiled.py)
export LEGMODEL_COMPILED ?= $(CURDIR)/cache/compiled

.PHONY: venv setup test test-fast chromium lint book bench reproduce clean

venv: $(STAMP)

# The venv and the JavaScript do not depend on each other: made side by side (npm's 8-10 s inside
# pip's 40) by a sub-make, so that goals given together (`make clean book`) still run one after another.
setup:
	@$(MAKE) --no-print-directory --jobs=2 $(STAMP) $(NODE_STAMP)

# Rebuilt when missing or older than the requirements (or the package metadata).
$(STAMP): environment.txt
	@echo ">> creating $(VENV) from environment.txt"
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet --no-compile -r environment.txt
	@# pip byte-compiles one file at a time (30 of its 58 s here); compileall uses every core. A file that
	@# does not compile (a package's test data) only goes without its cache, as it would under pip.
	-$(PY) -m compileall -q -j 0 $(VENV)/lib >/dev/null
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

# make test = lint + the quick book (its solves are cached) + every test, the browser test included:
# a test file per core (pytest-xdist), then the tests that time a run's processes, alone (exit 5:
# PYTEST_ARGS such as -k left none of them). PYTEST_ARGS takes -k, --durations, ...; not -m.
PARALLEL := -n auto --dist loadfile
SERIAL = $(PY) -m pytest -m serial $(PYTEST_ARGS) || [ $$? -eq 5 ]
test: setup chromium
	$(PY) -m ruff check .
	$(PY) -m legmodel book --quick
	$(PY) -m pytest $(PARALLEL) -m "not serial" $(PYTEST_ARGS)
	$(SERIAL)

# the unit tests alone, without the book and the browser (a fast inner loop)
test-fast: $(STAMP)
	$(PY) -m pytest $(PARALLEL) -m "not browser and not serial" $(PYTEST_ARGS)
	$(SERIAL)

# Debian's Chromium and its driver for the browser test (Playwright never downloads a browser here)
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  echo ">> installing Debian's chromium for the browser test"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null; }

lint: $(STAMP)
	$(PY) -m ruff check .

# JavaScript the book serves itself (MathJax, require.js, the widgets manager), pinned by the lock file.
$(NODE_STAMP): package.json package-lock.json
	npm ci --no-audit --no-fund --loglevel=error
	touch $(NODE_STAMP)

book: setup
	$(PY) -m legmodel book $(if $(QUICK),--quick)

reproduce: $(STAMP)
	$(PY) -m legmodel reproduce --out results

bench: $(STAMP)
	$(PY) benchmarks/run.py

clean:
	rm -rf _build .pytest_cache .ruff_cache book/generated book/_vendor
