# Two commands a user needs: `make run` and `make test`.  Both create .venv on first use.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: venv run test bench report clean-venv

venv: $(STAMP)

$(STAMP): requirements.txt setup.py package.xml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	$(PY) -m pip install --quiet --no-deps --force-reinstall .
	touch $(STAMP)

# The package is reinstalled (non-editable, as a user gets it) on every run/test so the
# ament index and lib/cdsm_ros executables match the source tree.
install-self: $(STAMP)
	$(PY) -m pip install --quiet --no-deps --force-reinstall .

report: install-self
	$(PY) -m cdsm_core.cli report

run: install-self
	$(PY) -m cdsm_core.cli report

test: install-self
	$(PY) -m pytest -q

bench: install-self
	$(PY) bench/model.py
	$(PY) bench/control.py

clean-venv:
	rm -rf $(VENV)
