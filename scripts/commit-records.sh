#!/usr/bin/env bash
# Commits the study's new run records (results/) as a sweep writes them, so that what a long
# sweep has finished is in git even if the machine goes away (docs/EXPERIMENTS.md, "Records").
#
#   scripts/commit-records.sh [INTERVAL_SECONDS] [FOLDER]   # default: 300 s, results
#
# Every INTERVAL it stages FOLDER and, when a record is new or changed, commits only FOLDER
# (other staged changes are left alone), naming the records in the message. Stop it with
# Ctrl-C or kill. It never pushes.
set -euo pipefail
interval="${1:-300}"
folder="${2:-results}"
cd "$(git rev-parse --show-toplevel)"
while true; do
    if git add -- "$folder" 2> /dev/null && ! git diff --cached --quiet -- "$folder"; then
        new=$(git diff --cached --name-only -- "$folder" | grep '/selection.json$' |
            sed 's|/selection.json$||' | sort -u || true)
        count=$(printf '%s\n' "$new" | grep -c . || true)
        msg="results: $count run(s) recorded"
        if [ "$count" -gt 0 ]; then
            msg="$msg: $(printf '%s\n' "$new" | sed "s|^$folder/||" | head -5 | paste -sd ';' -)"
        fi
        # A commit of only these paths; retried when another git command holds the index.
        for _ in 1 2 3 4 5; do
            if git commit -q -m "$msg" -- "$folder"; then
                echo "$(date +%T) $msg"
                break
            fi
            sleep 5
        done
    fi
    sleep "$interval"
done
