# Set-up and the two commands of the README. Each target creates .venv on first use.
#   make run    the main job (today: reproduce the paper's figures and time the leg model)
#   make test   the whole test suite
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
# CPU build of PyTorch on these machines; elsewhere override, e.g. `make TORCH_SPEC=torch test`.
TORCH_SPEC ?= torch==2.13.0
export MUJOCO_GL ?= egl

.PHONY: run test paper bench setup clean

$(VENV)/.installed: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet "$(TORCH_SPEC)" -e ".[test]"
	touch $@

setup: $(VENV)/.installed

run: paper bench

paper: $(VENV)/.installed
	$(PY) docs/paper_figures.py --out docs/figures

bench: $(VENV)/.installed
	$(PY) tests/benchmarks/bench_mechanism.py

test: $(VENV)/.installed
	$(PY) -m pytest -q

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache
