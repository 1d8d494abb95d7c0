# Two entry points for a fresh machine: `make demo` and `make test`. Both create the
# virtual environment in .venv/ (with PYTHON, default python3, which must be >= 3.11),
# install the package with its dependencies, and install the Debian packages they need
# when missing: Mesa for offscreen rendering, and the venv package of a Debian python3.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test lint bench sysdeps venv clean

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null || { \
		echo "make: '$(PYTHON)' is not Python >= 3.11 (pushrecovery needs 3.11 or newer): give one, e.g. make PYTHON=python3.11 $(MAKECMDGOALS)" >&2; exit 2; }
	@bash tools/install-sysdeps.sh $(PYTHON)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --upgrade pip
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

sysdeps:
	@bash tools/install-sysdeps.sh $(PYTHON)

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
