# Set-up and the two commands of the README. Each target creates .venv on first use.
#   make run    the main job: train PPO on StepClimb on the CPU, then evaluate the policy
#   make test   the whole test suite (the newest gymnasium wheelleg allows)
#   make test-lowest   the suite again on the lowest gymnasium wheelleg claims, with RLlib (".[ray]")
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
# CPU build of PyTorch on these machines; elsewhere override, e.g. `make TORCH_SPEC=torch test`.
TORCH_SPEC ?= torch==2.13.0
export MUJOCO_GL ?= egl

.PHONY: run test test-lowest paper bench setup clean

$(VENV)/.installed: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet "$(TORCH_SPEC)" -e ".[test]"
	touch $@

setup: $(VENV)/.installed

RUN_DIR ?= runs/step_climb_s0

run: $(VENV)/.installed
	$(PY) -m wheelleg.training.train --task step_climb --run-dir $(RUN_DIR)
	$(PY) -m wheelleg.training.evaluate $(RUN_DIR) --episodes 100 --seed 1000 --json $(RUN_DIR)/eval_100.json

paper: $(VENV)/.installed
	$(PY) docs/paper_figures.py --out docs/figures

bench: $(VENV)/.installed
	$(PY) tests/benchmarks/bench_mechanism.py
	$(PY) tests/benchmarks/bench_physics.py --steps 10000
	$(PY) tests/benchmarks/bench_env.py --steps 3000
	$(PY) tests/benchmarks/timestep_study.py

test: $(VENV)/.installed
	$(PY) -m pytest -q

# ray[rllib] pins gymnasium to the lower end of wheelleg's range, so this install is that end
LOWEST_VENV ?= .venv-lowest
$(LOWEST_VENV)/.installed: pyproject.toml
	test -x $(LOWEST_VENV)/bin/python || $(PYTHON) -m venv $(LOWEST_VENV)
	$(LOWEST_VENV)/bin/python -m pip install --quiet "$(TORCH_SPEC)" -e ".[test,ray]"
	$(LOWEST_VENV)/bin/python -c "import gymnasium; assert gymnasium.__version__ == '1.2.2', gymnasium.__version__"
	touch $@

test-lowest: $(LOWEST_VENV)/.installed
	$(LOWEST_VENV)/bin/python -m pytest -q

clean:
	rm -rf $(VENV) $(LOWEST_VENV) *.egg-info .pytest_cache
