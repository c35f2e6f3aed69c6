# make hil: run the bench (vcan0 if it can be had, else python-can-remote on 127.0.0.1)
# make test: run the test suite. make lint: ruff, mypy and the import contracts (pinned versions).
# All create the virtual environment .venv on first use, with every extra at the versions of constraints.txt.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
EXTRAS := plot,remote,dask,mf4,test,lint
DURATION ?= 30
SCENARIO ?= slip-steps
OUT ?= runs/$(shell date +%Y%m%d-%H%M%S)
PACKAGES := tcc_can plant_sim tcu_emulator tcu_design hil

.PHONY: hil test lint clean venv

venv: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt -e '.[$(EXTRAS)]'
	$(BIN)/python -m hil.engines.warm_kernels  # compile the numba kernels into their on-disk cache now
	touch $@

hil: venv
	@bash tools/make-hil.sh "$(BIN)" "$(DURATION)" "$(SCENARIO)" "$(OUT)"

test: venv
	$(BIN)/python -m pytest -q

# all three run; the target fails if any of them does (mypy and import-linter read pyproject.toml)
lint: venv
	@status=0; \
	$(BIN)/ruff check $(PACKAGES) tests || status=1; \
	$(BIN)/mypy || status=1; \
	$(BIN)/lint-imports || status=1; \
	exit $$status

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .mypy_cache .ruff_cache .import_linter_cache
