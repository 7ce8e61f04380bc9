#!/usr/bin/env bash
# The paper's comparisons at equal budget: trains every model of the list below in turn with
# `trainer zoo`, ITERATIONS (default 300) RL iterations each, into
# results/reproduction/NAME-sSEED/. Each folder resumes where it stopped (a killed run loses
# at most the iterations since its last checkpoint), so rerunning this script continues the
# queue. The demonstrations are large and regenerable, so git ignores them; the IL network,
# the RL config, metrics and checkpoint are kept, which is all a resume needs.
#
#   nohup scripts/reproduction.sh > reproduction.log 2>&1 &
#
# Then `scripts/reproduction.sh --collect` writes results/reproduction.json and the curves.
set -euo pipefail
cd "$(dirname "$0")/.."
iterations="${ITERATIONS:-300}"
# (model, seed): the paper's Table II rows this issue compares, most informative first.
queue=(
    "CPO123 1"
    "c1000+CPO 1"
    "s10+CPO 1"
    "s10+CPO_sparse 1"
    "TRPO123_c0.1 1"
    "CPO123 2"
    "c1000+CPO 2"
)
cargo build --release -p trainer
trainer=target/release/trainer
if [ "${1:-}" = "--collect" ]; then
    exec "$trainer" reproduction --runs results/reproduction --out results
fi
for entry in "${queue[@]}"; do
    read -r model seed <<<"$entry"
    out="results/reproduction/$model-s$seed"
    echo "== $(date -u +%FT%TZ) $model seed $seed -> $out"
    "$trainer" zoo "$model" --iterations "$iterations" --seed "$seed" --out "$out"
done
echo "== $(date -u +%FT%TZ) queue done"
