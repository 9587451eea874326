#!/usr/bin/env bash
# The command that made the shipped surrogates (run from the repository root, after
# datasets/make_datasets.sh):
#   bash datasets/make_models.sh
# Each model is written straight into its package-data location surrogate/models/<vehicle>/
# (installed with the wheel; found by frog predict/life/validate/report through
# importlib.resources).  Only model.json, weights.safetensors and parity.png go into the
# wheel (pyproject.toml); report.json and the other figures stay in the repository.
set -euo pipefail
TRAIN=${TRAIN:-.venv/bin/train-surrogate}
for veh in passenger freight; do
  $TRAIN --data datasets/$veh/train --test datasets/$veh/test --out surrogate/models/$veh \
    --trials 12 --ensemble 5 --seed 0 --json > /dev/null
done
