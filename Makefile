# sss_canonical_ros: `make demo` and `make test` do all the set-up on a fresh machine.
# Another Python: `make test PYTHON=python3.12` (3.10 to 3.13, the Pythons the ROS 2 Jazzy wheels
# are built for). The venv records its Python: a different one rebuilds .venv.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
SUPPORTED := 3.10 3.11 3.12 3.13
PYVERSION = import sys; print("%d.%d" % sys.version_info[:2])

PYVER := $(shell $(PYTHON) -c '$(PYVERSION)' 2>/dev/null)
ifeq ($(PYVER),)
# A pyenv shim (python3.12) runs only when pyenv selects such a version: pick the newest installed.
PYENV_PICK := $(shell command -v pyenv >/dev/null 2>&1 && pyenv versions --bare 2>/dev/null \
	| grep -E '^$(subst .,\.,$(patsubst python%,%,$(notdir $(PYTHON))))\.[0-9]+$$' | sort -V | tail -1)
ifneq ($(PYENV_PICK),)
export PYENV_VERSION := $(PYENV_PICK)
PYVER := $(shell PYENV_VERSION=$(PYENV_PICK) $(PYTHON) -c '$(PYVERSION)' 2>/dev/null)
endif
endif
STAMP := $(VENV)/.installed-python$(PYVER)

# Every target but clean needs a supported Python: refuse any other in one line.
ifneq ($(filter-out clean,$(or $(MAKECMDGOALS),venv)),)
ifeq ($(PYVER),)
$(error PYTHON=$(PYTHON) does not run; sss_canonical_ros needs Python 3.10 to 3.13, e.g. make test PYTHON=python3.12)
endif
ifeq ($(filter $(PYVER),$(SUPPORTED)),)
$(error PYTHON=$(PYTHON) is Python $(PYVER); sss_canonical_ros needs 3.10 to 3.13 (the ROS 2 Jazzy wheels), e.g. make test PYTHON=python3.12)
endif
endif

# Keep DDS discovery on loopback and away from other runs on this machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
ifndef ROS_DOMAIN_ID
ROS_DOMAIN_ID := $(shell echo $$(( RANDOM % 100 + 1 )))
endif
export ROS_DOMAIN_ID
export RMW_IMPLEMENTATION ?= rmw_fastrtps_cpp

.PHONY: figures venv test lint pytest demo bench bench-all clean parameter-table

venv: $(STAMP)

$(STAMP): requirements-dev.txt setup.py
	@# .venv is made here and nowhere else: one of another Python is rebuilt, never mixed.
	@if [ -x $(PY) ] && [ "$$($(PY) -c '$(PYVERSION)' 2>/dev/null)" != "$(PYVER)" ]; then \
		echo "$(VENV) is not Python $(PYVER): rebuilding it"; rm -rf $(VENV); fi
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements-dev.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@# setup.cfg installs scripts where `ros2 run` looks ($$base/lib/<package>); link them into bin.
	for s in $(VENV)/lib/sss_canonical_ros/*; do ln -sf "../lib/sss_canonical_ros/$$(basename $$s)" $(VENV)/bin/; done
	rm -f $(VENV)/.installed*
	touch $(STAMP)

# ruff; mypy (strict for core/ and io/, mypy.ini); the layer and cycle contracts (.importlinter).
# numpy < 2.3 (the last for Python 3.10) gives np.ndarray no default type arguments, so there
# every bare np.ndarray would be a missing-type-argument error: that one check is left to 3.11+.
NUMPY_TYPE_ARGS = import numpy; print(tuple(map(int, numpy.__version__.split(".")[:2])) >= (2, 3))
MYPY_FLAGS = $(if $(filter False,$(shell $(PY) -c '$(NUMPY_TYPE_ARGS)')),--disable-error-code type-arg)
lint: venv
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy $(MYPY_FLAGS)
	$(VENV)/bin/lint-imports --no-cache --no-logo

# The suite in TEST_JOBS processes (pytest-xdist), each in a DDS domain of its own (test/conftest.py).
TEST_JOBS ?= 2
pytest: venv
	$(PY) -m pytest -n $(TEST_JOBS)

test: lint pytest

demo: venv
	$(PY) -m sss_canonical_ros.demo.make --out out

# Benchmarks print tables; they time nothing in `make test`.
bench: venv
	$(PY) benchmarks/bench_core.py

bench-all: bench
	$(PY) benchmarks/bench_replay.py
	$(PY) benchmarks/bench_node.py
	$(PY) benchmarks/bench_simulate.py
	$(PY) benchmarks/bench_beyond_paper.py
	$(PY) benchmarks/bench_terrain.py

clean:
	rm -rf out build install log .pytest_cache .ruff_cache

# docs/node.md's parameter table, from core/parameters.py (test/test_node_docs.py holds it so).
parameter-table: venv
	$(PY) test/node_docs.py

# The pictures of README.md and docs/, made by the commands themselves (docs/img/ rewritten).
IMG := docs/img
XTF := test/data/xtf/scotsman-iver2.xtf
SSS := $(VENV)/bin/sss-canonical
FIGS := out/figures
figures: venv
	rm -rf $(FIGS) && mkdir -p $(FIGS)
	rm -f $(addprefix $(IMG)/,overview.png xtf_replay.png xtf_raw.png xtf_canonical.png \
		fig5_scotsman-iver2.png fig5_simulated.png pairs_simulated.png evenness.png altitude_trace.png \
		terrain_rays.png terrain_placement.png)
	$(PY) -m sss_canonical_ros.demo.make --out $(FIGS)/demo --no-node
	cp $(FIGS)/demo/overview.png $(IMG)/overview.png
	$(SSS) replay $(XTF) -o $(FIGS)/xtf -q --figure $(IMG)/xtf_replay.png \
		--png $(IMG)/xtf_canonical.png --png-raw $(IMG)/xtf_raw.png --png-width 800
	$(SSS) figures $(XTF) -o $(IMG) -q
	$(SSS) evenness $(XTF) -q --png $(IMG)/evenness.png
	$(SSS) sonar-altitude $(XTF) -q --png $(IMG)/altitude_trace.png
	$(SSS) simulate -o $(FIGS)/sim -q
	$(SSS) figures $(FIGS)/sim/bags/line_1 --params $(FIGS)/sim/params.yaml --max-pings 1500 \
		-o $(FIGS) -q
	mv $(FIGS)/fig5_line_1.png $(IMG)/fig5_simulated.png
	$(SSS) figures --pairs $(FIGS)/sim/pairs --pair l0-l2_p00160_sp --methods raw,cos2 \
		-o $(FIGS) -q
	mv $(FIGS)/pair_l0-l2_p00160_sp.png $(IMG)/pairs_simulated.png
	$(PY) benchmarks/study_terrain.py --figures $(IMG) --figures-only
	@echo "figures: $(IMG)/ rewritten"
