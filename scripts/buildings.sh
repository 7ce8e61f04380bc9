#!/usr/bin/env bash
# Issue 12's training: the c1000+CPO_buildings recipe (trainer zoo --list), ITERATIONS
# (default 1000) CPO iterations, into results/c1000+CPO_buildings/. Resumable: rerunning it
# continues from the last checkpoint (every 5 iterations); the demonstrations are regenerable
# and ignored by git, the IL network, config, metrics and checkpoint are kept.
#
#   nohup scripts/buildings.sh > buildings.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/.."
iterations="${ITERATIONS:-1000}"
cargo build --release -p trainer
exec target/release/trainer zoo c1000+CPO_buildings --iterations "$iterations" --seed 1 \
    --out results/c1000+CPO_buildings
