#!/usr/bin/env bash
# The compact protocol's 78 runs (docs/REPRODUCTION.md), in the order the study's questions
# need them: a whole model at a time, and each of MJOLNIR-O and MJOLNIR-R under both readings
# of the partial rewards (the paper's text, then the reference code) before the next model;
# SAVN, the slowest, last. Resumable: recorded runs are skipped, a broken one resumes from its
# checkpoint, so it can be stopped and started again at any point, on any clone.
#
#   scripts/compact-grid.sh [OBJNAV_BINARY]     # default: objnav on the PATH
set -euo pipefail
objnav="${1:-objnav}"
cd "$(git rev-parse --show-toplevel)"
sweep() { "$objnav" sweep "configs/studies/$1.toml" --eval --quiet --only "model.kind=$2"; }
sweep compact-text gcn
sweep compact-text mjolnir-o
sweep compact-reference mjolnir-o
sweep compact-text mjolnir-r
sweep compact-reference mjolnir-r
sweep compact-text savn
