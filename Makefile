# Two commands a user needs: `make run` and `make test`.  Both create .venv on first use.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: venv install-self run sim test bench soak report reference-bags docs clean-venv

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

# The paper's experiment through the ROS 2 graph (four nodes + recorder), all three laws:
# bags in bags/latest/<law>, comparison table printed, figures in bags/latest/figures.
run: install-self
	$(VENV)/bin/cdsm run --law all --out bags/latest

# The same experiment headless (one process, ~1 s per law): bags and figures in bags/sim.
sim: install-self
	$(VENV)/bin/cdsm sim --law all --out bags/sim --figures

test: install-self
	$(PY) -m pytest -q -rs --durations=15

# The small reference runs kept in git (bags/reference/<law>, compressed, the metric topics
# only; under 5 MB for all three); test/io/test_reference_bags.py reads them.
reference-bags: install-self
	rm -rf bags/reference
	$(PY) -m cdsm_ros.bringup --law all --out bags/reference --reference --no-analysis
	rm -rf bags/reference/logs bags/reference/summary.json

bench: install-self
	$(PY) bench/model.py
	$(PY) bench/control.py
	$(PY) bench/latency.py
	$(PY) bench/bag.py
	$(PY) bench/trajectory.py

# The graph's dependability on a loaded machine: 10 x `cdsm run --law all` without, then
# with two busy loops beside it (~20 min on a 2-core VM); runs in runs/soak (git-ignored).
soak: install-self
	$(PY) bench/soak.py --runs 10 --out runs/soak

# config/nodes.yaml, docs/GUIDE.md's parameter table and docs/CONFIG.md, from the schemas in the code
docs: $(STAMP)
	$(PY) -m cdsm_core.reference_docs --write

clean-venv:
	rm -rf $(VENV)
