# Two commands do everything on a fresh machine with Python 3.11 and pip:
#   make demo   set up .venv, reproduce the paper scenario, print where the results are
#   make test   set up .venv, run the whole test suite
# (make sweep runs the default sweep into $(OUT)/sweep; make screenshots writes the rerun
#  viewer's screenshots into docs/figures, in a virtual display)
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= out

.PHONY: demo sweep test check smoke docs screenshots clean

$(STAMP): pyproject.toml constraints.txt
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade "pip>=24"
	@# setuptools notes every editable install of a flat layout with a UserWarning; it is
	@# informational (the project's folders are meant to be imported), so it is not shown
	PYTHONWARNINGS=ignore::UserWarning $(BIN)/python -m pip install -q -c constraints.txt -e ".[test]"
	@touch $@

demo: $(STAMP)
	$(BIN)/asc-testbed reproduce --out $(OUT)/reproduce
	@echo "open the recordings: $(BIN)/asc-testbed view $(OUT)/reproduce"

sweep: $(STAMP)
	$(BIN)/asc-testbed sweep --out $(OUT)/sweep

# the suite on TEST_WORKERS processes (pytest-xdist; 2 = the cores of the reference machine).
# The solved passages and LQR gains are kept for the next make test in TEST_SOLVES (keyed by
# the controller's sources and the pinned versions; TEST_SOLVES= solves everything again).
# Python's bytecode is written even where PYTHONDONTWRITEBYTECODE is set (into __pycache__,
# beside numba's kernels): each of the suite's ~70 Python processes would otherwise compile
# the testbed's sources again (~0.3 s each) and each worker rewrite every test module's
# asserts (collection 10.6 s instead of 4.5 s)
TEST_WORKERS ?= 2
TEST_SOLVES ?= .cache/test-solves-$(shell cat constraints.txt pyproject.toml | sha256sum | cut -c1-12)
test: $(STAMP)
	PYTHONDONTWRITEBYTECODE= ASC_TESTBED_TEST_SOLVES=$(if $(TEST_SOLVES),$(abspath $(TEST_SOLVES))) \
	  $(BIN)/python -m pytest -q -n $(TEST_WORKERS)

# the model, kernel, contract and MuJoCo tests on another Python (default: pyenv's newest 3.13)
SMOKE_PY ?= $(shell ls -d "$$(pyenv root 2>/dev/null)"/versions/3.13*/bin/python 2>/dev/null | tail -1)
SMOKE_VENV := .venv-smoke
smoke:
	@if [ -z "$(SMOKE_PY)" ]; then echo "smoke: no Python 3.13 found (set SMOKE_PY=/path/to/python)"; exit 0; fi; \
	set -e; test -x $(SMOKE_VENV)/bin/python || $(SMOKE_PY) -m venv $(SMOKE_VENV); \
	$(SMOKE_VENV)/bin/python -m pip install -q --upgrade "pip>=24"; \
	PYTHONWARNINGS=ignore::UserWarning $(SMOKE_VENV)/bin/python -m pip install -q -c constraints.txt -e ".[test]"; \
	$(SMOKE_VENV)/bin/python --version; \
	$(SMOKE_VENV)/bin/python -m pytest -q -p no:cacheprovider tests/test_model.py tests/test_kinematics.py \
	  tests/test_contract.py tests/test_fast.py

# the real rerun viewer in a virtual display (Debian: xvfb xauth mesa-vulkan-drivers); not in CI
screenshots: $(STAMP)
	@$(BIN)/python -c "import sys; from experiments.tools.screenshots import INSTALL, missing_tools as m; \
	  sys.exit(0) if not m() else sys.exit('missing: ' + ', '.join(m()) + '; install once: ' + INSTALL)"
	xvfb-run -a -s "-screen 0 1600x1000x24" $(BIN)/python -m experiments.tools.screenshots \
	  --out docs/figures --work $(OUT)/screenshots

docs: $(STAMP)
	$(BIN)/python -m experiments.tools.reference

check: $(STAMP)
	$(BIN)/ruff check controller experiments asc_testbed examples tests

clean:
	rm -rf $(VENV) $(SMOKE_VENV) $(OUT) .pytest_cache .cache
