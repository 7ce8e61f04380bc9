#!/usr/bin/env bash
# Issue 12's training: the c1000+CPO_buildings recipe (scripts/train.sh).
#
#   nohup scripts/buildings.sh > buildings.log 2>&1 &
exec "$(dirname "$0")/train.sh" c1000+CPO_buildings
