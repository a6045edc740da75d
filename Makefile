# vpush: two commands do everything. `make book` builds the whole book on the paper's settings,
# `make test` runs the tests (including every notebook on small settings). Both create .venv first.
SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.vpush-installed

# The NASA Valkyrie description: $VPUSH_VALKYRIE_DIR, else ../shared/robots/valkyrie when it exists,
# else the robot_descriptions package downloads it (see README).
ifeq ($(VPUSH_VALKYRIE_DIR),)
  ifneq ($(wildcard ../shared/robots/valkyrie/valkyrie_sim.urdf),)
    export VPUSH_VALKYRIE_DIR := $(abspath ../shared/robots/valkyrie)
  endif
endif
export MPLBACKEND := Agg

.PHONY: venv test book book-small bench train clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[dev]'
	$(PY) -m ipykernel install --sys-prefix --name python3 >/dev/null
	@touch $@

test: $(STAMP)
	$(PY) -m pytest -q

book: $(STAMP)
	$(PY) book/build.py --settings full

book-small: $(STAMP)
	$(PY) book/build.py --settings small

bench: $(STAMP)
	$(PY) bench/run.py

train: $(STAMP)
	$(PY) -m vpush_lib train --out data/policy --resume

clean:
	rm -rf book/_build book/chapters
