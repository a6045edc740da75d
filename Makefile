# vpush: two commands do everything. `make book` builds the whole book on the paper's settings,
# `make test` runs the tests (including every notebook on small settings). Both create .venv first.
SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.vpush-installed
# Test processes (pytest-xdist): one per core of a 2-core laptop; `make test TEST_WORKERS=0` runs in one.
TEST_WORKERS ?= 2

# The NASA Valkyrie description: $VPUSH_VALKYRIE_DIR, else ../shared/robots/valkyrie when it exists,
# else the robot_descriptions package downloads it (see README).
ifeq ($(VPUSH_VALKYRIE_DIR),)
  ifneq ($(wildcard ../shared/robots/valkyrie/valkyrie_sim.urdf),)
    export VPUSH_VALKYRIE_DIR := $(abspath ../shared/robots/valkyrie)
  endif
endif
export MPLBACKEND := Agg

.PHONY: venv test test-quick book book-small bench train clean lab lock sysdeps sysdeps-book

venv: $(STAMP)

# Debian's packages the book and the tests need besides Python's: graphviz's `dot` draws the paper's
# diagrams (the book), headless chromium opens the built pages (a test). Installed when missing and
# the user is root (as in CI and containers); otherwise make stops before any work, naming them.
define need_debian
	@missing=""; \
	for pair in $(1); do cmd=$${pair%%:*}; pkg=$${pair#*:}; command -v $$cmd >/dev/null 2>&1 || missing="$$missing $$pkg"; done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing Debian's$$missing"; \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null) \
	      || { echo "make: could not install Debian's$$missing"; exit 1; }; \
	  else echo "make: missing system packages:$$missing (install them: sudo apt-get install$$missing)"; exit 1; fi; \
	fi
endef

sysdeps:
	$(call need_debian,dot:graphviz chromium:chromium)

sysdeps-book:
	$(call need_debian,dot:graphviz)

# Exact versions from requirements.lock (Linux x86-64, Python 3.11; torch is the CPU build), then the
# project itself without resolving again (which also compiles vpush_lib/sim/pdloop.c, the PD loop);
# pyproject.toml keeps the ranges for library users.
$(STAMP): requirements.lock pyproject.toml setup.py vpush_lib/sim/pdloop.c
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements.lock
	$(PY) -m pip install -q --no-deps -e .
	$(PY) -m ipykernel install --sys-prefix --name python3 >/dev/null
	@touch $@

test: sysdeps $(STAMP)
	$(VENV)/bin/ruff check vpush_lib tests bench book
	OMP_NUM_THREADS=1 $(PY) -m pytest -q --durations=15 -n $(TEST_WORKERS) --dist loadfile  # one OpenMP thread: t-SNE spin-waits 6x slower beside another process

# The fast tier: the tests that need no simulated robot and take seconds (marker `quick`,
# tests/conftest.py); for a change's first check. `make test` stays the whole suite.
test-quick: $(STAMP)
	OMP_NUM_THREADS=1 $(PY) -m pytest -q -m quick -n $(TEST_WORKERS) --dist loadfile

# `make book FRESH=1` collects every trial table anew (VPUSH_FRESH=1, vpush_lib/trials/store.py);
# otherwise a committed table in data/trials/ is used where its key matches the code and settings.
book: sysdeps-book $(STAMP)
	$(if $(FRESH),VPUSH_FRESH=1 )$(PY) book/build.py --settings full

book-small: sysdeps-book $(STAMP)
	$(PY) book/build.py --settings small

bench: $(STAMP)
	$(PY) bench/run.py

train: $(STAMP)
	$(PY) -m vpush_lib train --out data/policy --resume

# JupyterLab on the chapters, with the project's kernel and VPUSH_VALKYRIE_DIR (exported above).
# `make lab LAB_ARGS=--no-browser` for a headless server; as root (containers) it adds --allow-root.
lab: $(STAMP)
	$(VENV)/bin/jupyter lab --ServerApp.root_dir=notebooks $(if $(filter 0,$(shell id -u)),--allow-root) $(LAB_ARGS)

# Regenerate requirements.lock from the current .venv: exact versions, no nvidia-* wheels (torch is
# the CPU build, its local label dropped so that the pin reads torch==2.13.0).
lock:
	{ echo "# Exact versions for Linux x86-64, Python 3.11, from \`make lock\` (pip freeze of .venv)."; \
	  $(PY) -m pip freeze --exclude-editable | grep -v -i '^nvidia-' | sed -E 's/^(torch==[^+]*)\+cpu$$/\1/'; } > requirements.lock

clean:
	rm -rf book/_build book/chapters
