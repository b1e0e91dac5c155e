# Two entry points: `make demo` and `make test`. Both create .venv and build on a fresh machine.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
SAMPLE := data/samples/flat_target.ply
RUST_SOURCES := $(shell find crates -name '*.rs' -o -name Cargo.toml) Cargo.toml pyproject.toml

.PHONY: demo test build venv rust-test py-test lint clean browser

venv: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet "maturin>=1.5,<2" numpy scipy trimesh matplotlib plotly pytest ruff jsonschema \
		hypothesis "dask[distributed]>=2024.1" "pyarrow>=14"
	touch $@

build: $(VENV)/.built

# maturin's and pip's chatter goes to a log, shown only when the build fails.
$(VENV)/.built: $(VENV)/.installed $(RUST_SOURCES)
	@echo "building curvhist (log: $(VENV)/build.log)"
	@VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH \
		$(VENV)/bin/maturin develop --release --quiet > $(VENV)/build.log 2>&1 \
		|| { cat $(VENV)/build.log; exit 1; }
	@touch $@

demo: build
	@$(VENV)/bin/curvhist analyze $(SAMPLE) -o out

# Headless Chromium for tests/test_html_report.py (Debian's package). Never fails the build:
# without it (no root, no apt, no network) the browser test skips and says why.
browser:
	@if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then \
		true; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
		echo "installing chromium (apt-get) for the HTML report test"; \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) \
			>/tmp/curvhist-chromium-install.log 2>&1 \
			|| echo "warning: could not install chromium (see /tmp/curvhist-chromium-install.log); the browser test will skip"; \
	else \
		echo "warning: chromium not found and cannot be installed here (needs root and apt-get); the browser test will skip"; \
	fi

rust-test:
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets --quiet -- -D warnings
	cargo test -p curvhist-core --quiet

py-test: build browser
	$(VENV)/bin/ruff check python tests bench
	$(VENV)/bin/ruff format --check python tests bench
	$(PY) -m pytest -q tests

lint: venv
	cargo fmt --all -- --check
	$(VENV)/bin/ruff check python tests bench

test: rust-test py-test

clean:
	rm -rf $(VENV) target out
