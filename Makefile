# Two commands do everything on a fresh machine with Python 3.11 and pip:
#   make demo   set up .venv, reproduce the paper scenario, print where the results are
#   make test   set up .venv, run the whole test suite
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= out

.PHONY: demo test check clean

$(STAMP): pyproject.toml constraints.txt
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade "pip>=24"
	$(BIN)/python -m pip install -q -c constraints.txt -e ".[test]"
	@touch $@

demo: $(STAMP)
	$(BIN)/asc-testbed asc
	$(BIN)/asc-testbed plan --out $(OUT)/plan_F0star50
	$(BIN)/asc-testbed plan --set 'control.window=[2.64,3.44]' --out $(OUT)/plan_window_2.64_3.44
	$(BIN)/asc-testbed run --quiet --out $(OUT)/mujoco_F0star50
	@echo "results: $(OUT)/plan_F0star50, $(OUT)/plan_window_2.64_3.44 (analytic) and $(OUT)/mujoco_F0star50 (MuJoCo): summary.json, timeseries.csv"

test: $(STAMP)
	$(BIN)/python -m pytest -q

check: $(STAMP)
	$(BIN)/ruff check controller experiments tests

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
