# Two entry points for a fresh machine: `make demo` and `make test`. Both create the
# virtual environment in .venv/, install the package with its dependencies, and install
# the Debian Mesa packages for offscreen rendering when they are missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test lint bench sysdeps venv clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --upgrade pip
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

sysdeps:
	@bash tools/install-sysdeps.sh

demo: $(STAMP) sysdeps
	$(BIN)/pushrecovery simulate --height 1.70 --mass 70 --force 150 --duration 0.75 \
		--angle 90 --profile triangle --out runs/demo

test: $(STAMP) sysdeps
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_loop.py

clean:
	rm -rf $(VENV) runs .pytest_cache
