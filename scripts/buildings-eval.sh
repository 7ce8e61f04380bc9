#!/usr/bin/env bash
# Issue 12's comparison table: a policy in f32 and int8, with and without the laser safety
# field, on the test maps (maze, clutter: 100 fixed pairs each) and on the 20 building
# validation maps (house, shop, warehouse, hall: 5 maps x 20 fixed pairs each).
# Writes OUT/eval-{f32,int8}{,-field}-{test,validation}.json (`trainer eval --json`) and
# prints one Markdown row per setting and map family: success / crash %.
#
# usage: scripts/buildings-eval.sh F32-FILE INT8-FILE OUT
#   e.g. scripts/buildings-eval.sh weights/default-f32.postcard weights/default-int8.postcard results/x
set -euo pipefail
cd "$(dirname "$0")/.."
f32=$1
int8=$2
out=$3
mkdir -p "$out"
trainer=target/release/trainer
[ -x "$trainer" ] || cargo build --release -q -p trainer
for numeric in f32 int8; do
    policy=$f32
    [ $numeric = int8 ] && policy=$int8
    for field in "" "-field"; do
        flag=()
        [ -n "$field" ] && flag=(--safety-field)
        "$trainer" eval --policy "$policy" --maps maze,clutter --episodes 100 "${flag[@]}" --json \
            > "$out/eval-$numeric$field-test.json"
        "$trainer" eval --policy "$policy" --maps validation --episodes 20 "${flag[@]}" --json \
            > "$out/eval-$numeric$field-validation.json"
    done
done
echo "| policy | field | maze | clutter | house | shop | warehouse | hall |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
for numeric in f32 int8; do
    for field in "" "-field"; do
        state=off
        [ -n "$field" ] && state=on
        row="| $numeric | $state |"
        for map in maze clutter; do
            row="$row $(grep -o "\"$map\":{[^}]*}" "$out/eval-$numeric$field-test.json" |
                sed -E 's/.*"success":([0-9.]+).*"crash":([0-9.]+).*/\1 \2/' |
                awk '{printf "%.0f / %.0f", 100*$1, 100*$2}') |"
        done
        for family in house shop warehouse hall; do
            row="$row $(grep -o "\"$family\":{[^}]*}" "$out/eval-$numeric$field-validation.json" |
                sed -E 's/.*"success":([0-9.]+).*"crash":([0-9.]+).*/\1 \2/' |
                awk '{printf "%.0f / %.0f", 100*$1, 100*$2}') |"
        done
        echo "$row"
    done
done
