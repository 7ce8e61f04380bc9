#!/usr/bin/env bash
# Trains a `trainer zoo` recipe for ITERATIONS (default 1000) RL iterations into
# results/RECIPE/. Resumable: rerunning it continues from the last checkpoint (every 5
# iterations); the demonstrations are regenerable and ignored by git, the IL network, config,
# metrics, selection scores and checkpoints are kept.
#
#   nohup scripts/train.sh c1000+CPO_decisive > decisive.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/.."
recipe="${1:?give a recipe name (trainer zoo --list)}"
iterations="${ITERATIONS:-1000}"
cargo build --release -p trainer
exec target/release/trainer zoo "$recipe" --iterations "$iterations" --seed 1 --out "results/$recipe"
