#!/usr/bin/env bash
# The comparison table: a policy in f32 and int8, alone and through the firmware
# controller's layers (the laser safety field, the deadlock escape, both, and every layer as
# the firmware runs them: detour, escape, field, rear limit), and the classical
# map-less baseline (`trainer eval --planner move-base`, docs/baseline.md) on the same pairs:
# the test maps (maze, clutter: 100 fixed pairs each) and the 20 building validation maps
# (house, shop, warehouse, hall: 5 maps x 20 fixed pairs each).
# Writes OUT/eval-{f32,int8}{,-field,-escape,-field-escape,-all}-{test,validation}.json and
# OUT/eval-move-base-{test,validation}.json (`trainer eval --json`) and prints one Markdown
# row per setting: success / crash % per map or family.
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
    # File suffix, then the --layers value: the network alone, each layer set measured.
    for pair in ":none" "-field:field" "-escape:escape" "-field-escape:field,escape" "-all:all"; do
        suffix=${pair%%:*} layers=${pair#*:}
        "$trainer" eval --policy "$policy" --maps maze,clutter --episodes 100 --layers "$layers" --json \
            > "$out/eval-$numeric$suffix-test.json"
        "$trainer" eval --policy "$policy" --maps validation --episodes 20 --layers "$layers" --json \
            > "$out/eval-$numeric$suffix-validation.json"
    done
done
"$trainer" eval --planner move-base --maps maze,clutter --episodes 100 --json > "$out/eval-move-base-test.json"
"$trainer" eval --planner move-base --maps validation --episodes 20 --json > "$out/eval-move-base-validation.json"

# One row: the label's cells, then success / crash % per map and family of OUT/eval-NAME-*.json.
row() {
    local line="$1" name=$2
    for map in maze clutter; do
        line="$line $(grep -o "\"$map\":{[^}]*}" "$out/eval-$name-test.json" |
            sed -E 's/.*"success":([0-9.]+).*"crash":([0-9.]+).*/\1 \2/' |
            awk '{printf "%.0f / %.0f", 100*$1, 100*$2}') |"
    done
    for family in house shop warehouse hall; do
        line="$line $(grep -o "\"$family\":{[^}]*}" "$out/eval-$name-validation.json" |
            sed -E 's/.*"success":([0-9.]+).*"crash":([0-9.]+).*/\1 \2/' |
            awk '{printf "%.0f / %.0f", 100*$1, 100*$2}') |"
    done
    echo "$line"
}
echo "| policy | field | escape | maze | clutter | house | shop | warehouse | hall |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for numeric in f32 int8; do
    for layers in "" "-field" "-escape" "-field-escape" "-all"; do
        field=off escape=off
        [[ $layers == *field* ]] && field=on
        [[ $layers == *escape* ]] && escape=on
        [[ $layers == -all ]] && field="on, detour, rear limit" && escape=on
        row "| $numeric | $field | $escape |" "$numeric$layers"
    done
done
row "| move_base (no map) | - | - |" move-base
