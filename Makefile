# The README's two commands: `make demo` and `make test`. Both set up .venv on a fresh machine.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= $(MUJOCO_GL)

.PHONY: demo test bench os-deps clean

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "hri_sim needs Python 3.11 or 3.12; '$(PYTHON)' is not on PATH. Set PYTHON=python3.11 (or install it)"; exit 1; }
	@$(PYTHON) -c 'import sys; v=sys.version_info; sys.exit(0 if (3,11)<=v[:2]<=(3,12) else "hri_sim needs Python 3.11 or 3.12 (dm-control has no 3.13 wheels); found %d.%d. Set PYTHON=python3.11" % v[:2])'
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,bench]'
	@touch $(STAMP)

# MuJoCo renders offscreen through EGL (or OSMesa with MUJOCO_GL=osmesa); install the GL
# libraries when they are missing and we may, otherwise say exactly what is needed.
os-deps:
	@if [ "$(MUJOCO_GL)" = "osmesa" ]; then libs="libOSMesa.so"; pkgs="libosmesa6"; \
	else libs="libEGL.so.1 libOpenGL.so.0"; pkgs="libegl1 libopengl0 libgl1-mesa-dri"; fi; \
	missing=0; for l in $$libs; do ldconfig -p | grep -q "$$l" || missing=1; done; \
	[ -e /usr/lib/x86_64-linux-gnu/dri/swrast_dri.so ] || [ -e /usr/lib/aarch64-linux-gnu/dri/swrast_dri.so ] || [ "$(MUJOCO_GL)" = "osmesa" ] || missing=1; \
	if [ $$missing = 1 ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing OS packages for MuJoCo rendering: $$pkgs"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$pkgs >/dev/null; \
	  else echo "MuJoCo offscreen rendering needs the OS packages: $$pkgs (e.g. sudo apt-get install $$pkgs)"; exit 1; fi; \
	fi

# os-deps on every run (a look at ldconfig when nothing is missing): the packages depend on
# MUJOCO_GL, which may differ from the run that made .venv.
demo: $(STAMP) os-deps
	$(VENV)/bin/hri-sim demo

test: $(STAMP) os-deps
	$(PY) -m pytest -n 2 -q

# One BLAS/OpenCV thread: the benchmarks compare single-threaded detectors.
bench: export OMP_NUM_THREADS = 1
bench: $(STAMP) os-deps
	$(VENV)/bin/hri-sim bench tags
	$(VENV)/bin/hri-sim bench sim
	$(VENV)/bin/hri-sim bench env

clean:
	rm -rf $(VENV) build *.egg-info
