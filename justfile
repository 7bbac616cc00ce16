# objnav's everyday commands; `.ci/run` is the canonical CI list and needs no `just`.
set shell := ["bash", "-euo", "pipefail", "-c"]

_default:
    @just --list --unsorted

# Format everything.
fmt:
    cargo fmt --all

# Check formatting, as CI does.
fmt-check:
    cargo fmt --all -- --check

# Clippy with warnings as errors, as in CI.
lint:
    cargo clippy --workspace --all-targets --locked -- -D warnings

# Unit, property, integration and golden tests, in release (burn's debug build is ~33x slower).
test:
    cargo test --workspace --release --locked

# Longer property run of the pure crates.
props n="1024":
    PROPTEST_CASES={{n}} cargo test --release --locked -p reward-shaping -p scene-core

# API docs with warnings as errors.
doc:
    RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked

# Over `--workspace`, so features resolve as for `just test` and its release build of burn is
# reused; `cargo bench -p benches` resolves them for the benches crate alone (indicatif's
# portable-atomic feature, matrixmultiply's cgemm, … are off there) and rebuilds burn once.
# Criterion benchmarks: all, one area (`just bench scene`), options after `--`.
bench area="*" *args:
    cargo bench --workspace --locked --bench '{{area}}' {{args}}

# Compile every bench and run each once (no timing).
bench-check:
    cargo test --workspace --release --locked --bench '*'

# Everything CI checks, cheapest first.
ready: fmt-check lint test doc bench-check

# Run the CI script itself.
ci:
    bash .ci/run

# Fault trials: kill -9 at random moments, a full disk, a read-only run folder, two owners
# (docs/RELIABILITY.md); the tmpfs trials need root. About a minute per ten trials.
faults trials="20":
    cargo build --release --locked -p objnav
    python3 scripts/faults.py --trials {{trials}}

# Coverage-guided fuzzing of every loader, RUNS executions each (needs nightly and
# `cargo install cargo-fuzz`; docs/RELIABILITY.md).
fuzz runs="1000000":
    bash scripts/fuzz.sh {{runs}}
