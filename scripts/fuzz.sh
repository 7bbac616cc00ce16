#!/usr/bin/env bash
# Coverage-guided fuzzing of every loader (docs/RELIABILITY.md, "Fuzzing"):
#
#   scripts/fuzz.sh [RUNS] [TARGET...]    # default: 1,000,000 executions of each target
#
# Needs a nightly toolchain and cargo-fuzz (`rustup toolchain install nightly`,
# `cargo install cargo-fuzz`). Seeds come from the repository (configs, fuzz/seeds) and from
# the shipped data (a scene cut to a few objects, a layout, a prepared scene at 7 px); the
# corpus grows in fuzz/corpus/TARGET and crashes land in fuzz/artifacts/TARGET (both
# ignored by git: a crash becomes a regression test in the normal suite instead).
# Prints one table row per target: executions, seconds, coverage, corpus size, crashes.
set -euo pipefail
runs="${1:-1000000}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(scene_json layout_npy prepared_scene run_config checkpoint_sidecar episode_file)
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
bin="$root/target/release/objnav"
[ -x "$bin" ] || cargo build --release --locked -p objnav
data="${OBJNAV_DATA_DIR:-}"
if [ -z "$data" ]; then
    # The shipped data, extracted on first use; the binary says where.
    data=$("$bin" scenes --json 2>&1 >/dev/null | sed -n 's/.*shipped with objnav (\(.*\)).*/\1/p' | head -1)
fi
[ -d "$data/ithor" ] || { echo "no iTHOR data found (set OBJNAV_DATA_DIR)" >&2; exit 1; }

seeds="$root/fuzz/corpus"
mkdir -p "$seeds"/{scene_json,layout_npy,prepared_scene,run_config,checkpoint_sidecar,episode_file}
# A real scene cut to its floor and four objects (a whole dump is 100 KB and slows every run).
python3 - "$data/ithor/objects/FloorPlan405.json" "$seeds/scene_json/FloorPlan405-cut.json" <<'EOF'
import json, sys
objs = json.load(open(sys.argv[1]))
objs = objs if isinstance(objs, list) else list(objs.values())
keep = [o for o in objs if o["objectType"] == "Floor"] + [o for o in objs if o["objectType"] != "Floor"][:4]
json.dump(keep, open(sys.argv[2], "w"))
EOF
cp "$data/ithor/layouts/FloorPlan425-layout.npy" "$seeds/layout_npy/"
cp configs/*.toml "$seeds/run_config/" 2>/dev/null || true
cp fuzz/seeds/checkpoint_sidecar/* "$seeds/checkpoint_sidecar/"
cp fuzz/seeds/episode_file/* "$seeds/episode_file/"
prep="$(mktemp -d)"
trap 'rm -rf "$prep"' EXIT
"$bin" prepare --scenes FloorPlan425 --resolution 7 --out "$prep" --quiet
file=$(ls "$prep"/*.prep | head -1)
# Mode byte 0: the whole file; 1: a payload the target seals with a valid header (48 bytes).
{ printf '\000'; head -c 8192 "$file"; } > "$seeds/prepared_scene/whole-head"
# (head before tail: tail reads all head writes, so no SIGPIPE trips pipefail.)
{ printf '\001'; head -c $((48 + 8192)) "$file" | tail -c +49; } > "$seeds/prepared_scene/payload-head"

cd fuzz
cargo +nightly fuzz build -s none -O >/dev/null
echo "| target | executions | seconds | coverage (edges) | corpus | crashes |"
echo "| --- | --- | --- | --- | --- | --- |"
status=0
for t in "${targets[@]}"; do
    log="$(mktemp)"
    start=$(date +%s)
    set +e
    cargo +nightly fuzz run -s none -O "$t" -- -runs="$runs" -max_len=16384 -rss_limit_mb=4096 \
        -print_final_stats=1 >"$log" 2>&1
    rc=$?
    set -e
    secs=$(( $(date +%s) - start ))
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
    corpus=$(ls corpus/"$t" | wc -l)
    crashes=$(ls artifacts/"$t" 2>/dev/null | wc -l)
    echo "| $t | ${execs:-?} | $secs | ${cov:-?} | $corpus | $crashes |"
    if [ "$rc" -ne 0 ]; then
        status=1
        tail -30 "$log" >&2
    fi
    rm -f "$log"
done
exit "$status"
