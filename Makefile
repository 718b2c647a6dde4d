# The two commands of the README. Both create the environment on first use.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test test-long lint lint-js docs clean chromium cluster bench-scale

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

## make run: install if needed and start the dashboard at http://127.0.0.1:8000
run: $(STAMP)
	$(VENV)/bin/suspension-studio serve

# The browser tests drive the system Chromium (Debian package "chromium"),
# never a browser downloaded by Playwright. Installed here when missing and
# we may (root with apt-get); otherwise the browser tests say what to do.
chromium:
	@if ! command -v chromium >/dev/null 2>&1 && [ ! -x /usr/bin/chromium ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing chromium (Debian) for the browser tests"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; \
	  else \
	    echo "chromium missing: sudo apt-get install chromium (browser tests need it)"; \
	  fi; \
	fi

# The dashboard's JavaScript linter: Biome, pinned in package.json and
# package-lock.json (npm registry), installed into node_modules/ by npm ci
# when node_modules is missing or older than the lock file.
NODE_STAMP := node_modules/.package-lock.json

$(NODE_STAMP): package.json package-lock.json
	npm ci --no-audit --no-fund
	touch $(NODE_STAMP)

## make lint-js: lint and format-check static/js (biome.json says how)
lint-js: $(NODE_STAMP)
	npx --no-install biome ci static

## make lint: Python (ruff lint and format check, mypy --strict, the import-linter
## contracts of core's layers) and the dashboard's JS (Biome)
lint: $(STAMP) lint-js
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy
	$(VENV)/bin/lint-imports

## make docs: the documentation site (MkDocs, Material) in var/site; a broken link or
## reference fails the build (--strict)
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --site-dir var/site

## make test: install if needed, lint, build the docs, then the test suite with coverage
## on both cores (pytest-xdist, a test file per worker), the 20 slowest printed. The long
## fuzzing and load runs (marker "long") are make test-long's.
test: $(STAMP) chromium lint docs
	mkdir -p var
	$(PY) -m pytest -n 2 --dist loadfile -m "not long" --cov=core --cov=app --cov-report=term:skip-covered --cov-report=json:var/coverage.json

## make test-long: the long runs alone and one at a time, each with the machine to itself
## (the schemathesis CLI over every operation and phase, 20 clients for 20 s); CI runs
## them after make test
test-long: $(STAMP)
	$(PY) -m pytest -m long

## make cluster: PostgreSQL, a Dask scheduler, two Dask workers and two API replicas on
## loopback ports (URLs printed); Ctrl-C stops them all. PostgreSQL runs as the postgres user.
cluster: $(STAMP)
	$(PY) -m app.cluster

## make bench-scale: python -m bench.scale --json (GA throughput, Dask overhead, stream latency)
bench-scale: $(STAMP)
	$(PY) -m bench.scale --json

clean:
	rm -rf $(VENV) node_modules .pytest_cache .mypy_cache .ruff_cache var/coverage.json var/site
