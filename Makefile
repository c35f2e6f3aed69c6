# make hil: run the bench (vcan0 if it can be had, else python-can-remote on 127.0.0.1)
# make test: run the test suite. Both create the virtual environment .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
DURATION ?= 30
SCENARIO ?= slip-steps
OUT ?= runs/$(shell date +%Y%m%d-%H%M%S)

.PHONY: hil test lint bench clean venv

venv: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $@

hil: venv
	@bash tools/make-hil.sh "$(BIN)" "$(DURATION)" "$(SCENARIO)" "$(OUT)"

test: venv
	$(BIN)/python -m pytest -q

lint: venv
	$(BIN)/pip install --quiet ruff
	$(BIN)/ruff check hil plant_sim tcu_emulator tests

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
