#!/usr/bin/env bash
# Ships a trained run as the default policy: exports its checkpoint as
# weights/default-f32.postcard and weights/default-int8.postcard (int8 calibrated on
# simulator observations), evaluates both on the test maps (maze, clutter; 100 fixed pairs
# each; the network alone, and int8 through every layer too), and writes the evaluation JSON, the plots (training curves, evaluation bars,
# trajectories) and the run's metrics to results/NAME/.
# weights/MANIFEST.md is then written by hand from what this prints. A run that scored its
# mean action (rl/selection.csv) ships its best checkpoint by that score (rl/best.bin), any
# other its last (rl/checkpoint.bin).
#
# usage: scripts/ship-default.sh RUN_DIR NAME      e.g. scripts/ship-default.sh runs/c1000+CPO/rl c1000+CPO
set -euo pipefail
cd "$(dirname "$0")/.."
run=$1
name=$2
out=results/$name
mkdir -p "$out"
trainer() { cargo run --release -q -p trainer -- "$@"; }
# Both files record the same commit: the code that exports them, on a clean tree (writing the
# first file would otherwise make the second one "-dirty").
if [ -n "$(git status --porcelain --untracked-files=no)" ]; then
    echo "commit first: the exports record the commit" >&2
    exit 1
fi
commit=$(git rev-parse HEAD)
checkpoint="$run/checkpoint.bin"
if [ -f "$run/best.bin" ]; then
    checkpoint="$run/best.bin"
fi
for numeric in f32 int8; do
    trainer export --checkpoint "$checkpoint" --numeric $numeric --name "$name" --git-commit "$commit" \
        --out weights/default-$numeric.postcard
    # The network alone: the record tests/shipped_weights.rs checks the file against.
    trainer eval --policy weights/default-$numeric.postcard --maps maze,clutter --episodes 100 \
        --layers none --json > "$out/eval-$numeric.json"
    echo "$numeric: $(cat "$out/eval-$numeric.json")"
done
# As the firmware runs it: through every layer.
trainer eval --policy weights/default-int8.postcard --maps maze,clutter --episodes 100 \
    --json > "$out/eval-int8-all-layers.json"
cp "$run/metrics.csv" "$run/config.json" "$out/"
if [ -f "$run/selection.csv" ]; then
    cp "$run/selection.csv" "$out/"
fi
trainer plot curves "$run" --out "$out/curves.png"
trainer plot eval "$out/eval-f32.json" "$out/eval-int8.json" --out "$out/eval.png"
# The paper's Fig. 5: trajectories on a test map (the first 30 pairs of each, int8).
for map in maze clutter; do
    trainer eval --policy weights/default-int8.postcard --maps $map --episodes 30 --layers none \
        --trajectories "$out/trajectories-$map.jsonl" > /dev/null
    trainer maps render --map $map --trajectories "$out/trajectories-$map.jsonl" -o "$out/$map-int8.png"
    rm "$out/trajectories-$map.jsonl"
done
