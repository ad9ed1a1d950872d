# Two entry points, each installing what it needs into .venv:
#   make report    - run the benchmark suites, write wmr-gym-report/ (untracked)
#   make test      - lint and run the test suite (two pytest-xdist workers)
#   make reference - refresh the committed reference report baselines/report/
#   make rllib     - .venv-rllib: Ray RLlib, which pins its own gymnasium (1.2.2)
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
RLLIB_VENV := .venv-rllib
# pip installs without compiling bytecode (every module of torch, Ray and the rest: more
# than half of the install's time); Python writes it at a module's first import instead,
# for the modules used, under .venv/pycache (not into the clone), also where
# PYTHONDONTWRITEBYTECODE is set (docs/development.md).
export PYTHONPYCACHEPREFIX := $(abspath $(VENV))/pycache
export PYTHONDONTWRITEBYTECODE :=

$(VENV)/.installed: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q --no-compile -c constraints.txt -e ".[dev,rl,onnx,ray,mpc]"
	touch $@

$(RLLIB_VENV)/.installed: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(RLLIB_VENV)
	$(RLLIB_VENV)/bin/python -m pip install -q --upgrade pip
	$(RLLIB_VENV)/bin/python -m pip install -q --no-compile -c constraints.txt -e ".[rllib]" pytest
	touch $@

.PHONY: install rllib test report reference bench
install: $(VENV)/.installed
rllib: $(RLLIB_VENV)/.installed

test: $(VENV)/.installed $(RLLIB_VENV)/.installed
	$(VENV)/bin/ruff check wmr_gym tests baselines benchmarks agents
	$(VENV)/bin/lint-imports
	@# The RLlib test (its own venv) spends most of its time waiting for Ray to start: it
	@# runs beside the main suite, and its output is printed when both are done. One
	@# import first compiles the gufuncs that both would load (docs/development.md).
	$(PY) -c "import wmr_gym"
	@log=$$(mktemp); \
	$(RLLIB_VENV)/bin/python -m pytest -q -p no:cacheprovider tests/test_rllib.py \
	    > $$log 2>&1 & rllib=$$!; \
	$(PY) -m pytest -q -n 2 --dist worksteal; main=$$?; \
	wait $$rllib; status=$$?; \
	echo "tests/test_rllib.py in $(RLLIB_VENV):"; cat $$log; rm -f $$log; \
	test $$main -eq 0 -a $$status -eq 0

report: $(VENV)/.installed
	$(PY) baselines/report.py --out wmr-gym-report --workers 2

reference: $(VENV)/.installed
	$(PY) baselines/report.py --out baselines/report --workers 2

bench: $(VENV)/.installed
	$(PY) benchmarks/env_speed.py
	$(PY) benchmarks/kernel_speed.py
	$(PY) benchmarks/sb3_vec_env_speed.py
	$(PY) benchmarks/harness_speed.py
	$(PY) benchmarks/csv_reference.py
	$(PY) benchmarks/sweep_speed.py
