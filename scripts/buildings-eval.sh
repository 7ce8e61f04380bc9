#!/usr/bin/env bash
# Issue 12's comparison table: a policy in f32 and int8, alone and through the firmware
# controller's layers (the laser safety field, the deadlock escape, both), on the test maps
# (maze, clutter: 100 fixed pairs each) and on the 20 building validation maps (house, shop,
# warehouse, hall: 5 maps x 20 fixed pairs each).
# Writes OUT/eval-{f32,int8}{,-field,-escape,-field-escape}-{test,validation}.json
# (`trainer eval --json`) and prints one Markdown row per setting: success / crash % per map
# or family.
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
    for layers in "" "-field" "-escape" "-field-escape"; do
        flag=()
        [[ $layers == *field* ]] && flag+=(--safety-field)
        [[ $layers == *escape* ]] && flag+=(--escape)
        "$trainer" eval --policy "$policy" --maps maze,clutter --episodes 100 "${flag[@]}" --json \
            > "$out/eval-$numeric$layers-test.json"
        "$trainer" eval --policy "$policy" --maps validation --episodes 20 "${flag[@]}" --json \
            > "$out/eval-$numeric$layers-validation.json"
    done
done
echo "| policy | field | escape | maze | clutter | house | shop | warehouse | hall |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for numeric in f32 int8; do
    for layers in "" "-field" "-escape" "-field-escape"; do
        field=off escape=off
        [[ $layers == *field* ]] && field=on
        [[ $layers == *escape* ]] && escape=on
        row="| $numeric | $field | $escape |"
        for map in maze clutter; do
            row="$row $(grep -o "\"$map\":{[^}]*}" "$out/eval-$numeric$layers-test.json" |
                sed -E 's/.*"success":([0-9.]+).*"crash":([0-9.]+).*/\1 \2/' |
                awk '{printf "%.0f / %.0f", 100*$1, 100*$2}') |"
        done
        for family in house shop warehouse hall; do
            row="$row $(grep -o "\"$family\":{[^}]*}" "$out/eval-$numeric$layers-validation.json" |
                sed -E 's/.*"success":([0-9.]+).*"crash":([0-9.]+).*/\1 \2/' |
                awk '{printf "%.0f / %.0f", 100*$1, 100*$2}') |"
        done
        echo "$row"
    done
done
