# bopask: `make demo` sets up and runs the pipeline on a built-in synthetic scene;
# `make test` sets up and runs the tests. Both install into .venv/ when needed.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test quick lint bench clean system-deps

system-deps:
	@# Open3D needs libusb and OpenMP; the report tests need Chromium; KOMO (robotic) needs LAPACK and GL.
	@# Debian packages, installed when missing.
	@missing=""; \
	for p in libusb-1.0-0 libgomp1 chromium liblapack3 libgl1 libglu1-mesa; do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing system packages:$$missing"; \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing >/dev/null; \
	fi

$(STAMP): pyproject.toml requirements-lmms-eval.txt constraints.txt
	@$(MAKE) --no-print-directory system-deps
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -c constraints.txt -e '.[all]'
	$(BIN)/pip install -q --no-deps -c constraints.txt -r requirements-lmms-eval.txt
	touch $(STAMP)

setup: $(STAMP)

demo: setup
	$(BIN)/bopask demo

lint: setup
	$(BIN)/ruff check src tests bench

test: setup lint
	$(BIN)/python -m pytest

quick: setup lint  # the quick tier: every test not marked slow
	$(BIN)/python -m pytest -m "not slow"

bench: setup
	$(BIN)/python -m bench

clean:
	rm -rf $(VENV) out .pytest_cache
