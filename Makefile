# Two entry points: `make demo` and `make test`. Both create .venv and build on a fresh machine.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
SAMPLE := data/samples/flat_target.ply
RUST_SOURCES := $(shell find crates -name '*.rs' -o -name Cargo.toml) Cargo.toml pyproject.toml

.PHONY: demo test build venv rust-test py-test lint clean

venv: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet "maturin>=1.5,<2" numpy scipy trimesh matplotlib plotly pytest ruff jsonschema
	touch $@

build: $(VENV)/.built

$(VENV)/.built: $(VENV)/.installed $(RUST_SOURCES)
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH \
		$(VENV)/bin/maturin develop --release --quiet
	touch $@

demo: build
	$(VENV)/bin/curvhist analyze $(SAMPLE) -o out

rust-test:
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets --quiet -- -D warnings
	cargo test -p curvhist-core --quiet

py-test: build
	$(VENV)/bin/ruff check python tests bench
	$(VENV)/bin/ruff format --check python tests bench
	$(PY) -m pytest -q tests

lint: venv
	cargo fmt --all -- --check
	$(VENV)/bin/ruff check python tests bench

test: rust-test py-test

clean:
	rm -rf $(VENV) target out
