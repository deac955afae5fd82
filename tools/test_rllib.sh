#!/usr/bin/env bash
# The RLlib tests in their own venv: Ray pins gymnasium 1.2.x, the main venv has the newest.
# Also runs the env and agent tests on that gymnasium, since our code must work on it, and the
# fleet's two training paths (RLlib's ParallelPettingZooEnv, SB3 through SuperSuit: PettingZoo and
# SuperSuit come with the test extra and must work on Ray's gymnasium too).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${RLLIB_VENV:-.venv-ray}
python3 -m venv "$VENV"
"$VENV/bin/pip" install -q torch==2.13.0
"$VENV/bin/pip" install -q -e ".[test,distributed]"
"$VENV/bin/python" -c "import gymnasium, ray, pettingzoo, supersuit; print('gymnasium', \
gymnasium.__version__, 'ray', ray.__version__, 'pettingzoo', pettingzoo.__version__, \
'supersuit', supersuit.__version__)"
"$VENV/bin/python" -m pytest -q -m "ray or not slow" tests/agents tests/envs/test_registry.py \
    tests/multiagent/test_rllib_fleet.py tests/multiagent/test_training.py
