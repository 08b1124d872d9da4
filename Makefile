# lenssim: `make demo` renders the default scene, `make test` runs the tests. Both set up first.
PYTHON  ?= python3.11
VENV    := .venv
PY      := $(VENV)/bin/python
STAMP   := $(VENV)/.lenssim-installed
DEMO    ?= scenes/depth_of_field.yaml

.PHONY: setup llvm demo test bench lint docs clean

setup: $(STAMP) llvm

# The venv and an editable install with the test extras; redone only when pyproject.toml changes.
# opticalglass and rayoptics require PySide6 (Qt, ~675 MB) for GUIs that lenssim and its tests never
# import, and pip cannot drop one dependency: they are installed with --no-deps, everything else
# (including what their non-GUI modules import, listed in pyproject.toml) normally. A plain
# `pip install .` works too, and then brings PySide6 along.
# Debian and Ubuntu ship venv's ensurepip in a separate package (python3.11-venv); without it
# `-m venv` fails halfway and leaves a venv without pip: checked first, and removed on failure.
NO_DEPS := opticalglass rayoptics
$(STAMP): pyproject.toml tools/requirements.py
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) (Python 3.11+)"; exit 1; }
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || { echo "need Python 3.11+: $(PYTHON) is older"; exit 1; }
	@test -x $(PY) || $(PYTHON) -c 'import ensurepip, venv' 2>/dev/null || { echo "$(PYTHON) cannot create a virtual environment (no ensurepip); on Debian/Ubuntu: apt install $(notdir $(PYTHON))-venv"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV) || { rm -rf $(VENV); echo "$(PYTHON) -m venv failed (removed the half-made $(VENV)); on Debian/Ubuntu: apt install $(notdir $(PYTHON))-venv"; exit 1; }
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) tools/requirements.py --extra test --exclude $(NO_DEPS) > $(VENV)/requirements.txt
	$(PY) tools/requirements.py --extra test --only $(NO_DEPS) > $(VENV)/requirements-no-deps.txt
	$(PY) -m pip install --quiet -r $(VENV)/requirements.txt
	$(PY) -m pip install --quiet --no-deps -r $(VENV)/requirements-no-deps.txt
	$(PY) -m pip install --quiet --no-deps -e .
	touch $(STAMP)

# drjit's llvm_ad_* variants need libLLVM >= 16 (Debian 12's 14/15 abort on `fminimum`).
# Install Debian's libllvm19 when it is missing and we can (root + apt); otherwise lenssim falls
# back to scalar_rgb with a one-line warning.
llvm:
	@bash tools/ensure_llvm.sh

demo: setup
	$(VENV)/bin/lenssim render $(DEMO)

test: setup
	$(PY) -m pytest -q

bench: setup
	$(PY) benchmarks/bench_camera.py
	$(PY) benchmarks/bench_motion.py

# The API reference (pdoc, numpydoc docstrings) in build/api/; fails on any pdoc warning.
docs: setup
	$(PY) tools/build_docs.py build/api

lint: setup
	$(VENV)/bin/ruff check .

clean:
	rm -rf renders/*/ .pytest_cache
