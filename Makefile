# Two entry points, each installing what it needs into .venv:
#   make report    - run the benchmark suites, write wmr-gym-report/ (untracked)
#   make test      - lint and run the test suite
#   make reference - refresh the committed reference report baselines/report/
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python

$(VENV)/.installed: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e ".[dev,rl,onnx,ray]"
	touch $@

.PHONY: install test report reference bench
install: $(VENV)/.installed

test: $(VENV)/.installed
	$(VENV)/bin/ruff check wmr_gym tests baselines benchmarks agents
	$(PY) -m pytest -q

report: $(VENV)/.installed
	$(PY) baselines/report.py --out wmr-gym-report

reference: $(VENV)/.installed
	$(PY) baselines/report.py --out baselines/report

bench: $(VENV)/.installed
	$(PY) benchmarks/env_speed.py
	$(PY) benchmarks/sb3_vec_env_speed.py
	$(PY) benchmarks/harness_speed.py
	$(PY) benchmarks/csv_reference.py
	$(PY) benchmarks/sweep_speed.py
