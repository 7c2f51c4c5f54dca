#!/usr/bin/env bash
# Fuzzes every parser (views, pts, definition, obj, gltf, modes, the app's
# project file) for SECONDS
# each (default 600) from SEED (default: random) and prints the table that
# docs/reliability.md keeps. Built with the dev profile on purpose: optimised
# (Cargo.toml), with overflow checks and debug assertions, so that more goes
# wrong loudly. An input that panics is saved under target/fuzz-crashes/;
# `target/debug/fuzz replay PARSER FILE` runs it again.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
seed=${2:-$RANDOM}
cargo build --quiet -p faceadapt-tests --bin fuzz
echo "seed $seed, $(date -u +%Y-%m-%d), $(nproc) cores: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo
echo "| parser | seconds | inputs | inputs/s | accepted | error kinds | panics | slowest input |"
echo "|---|---|---|---|---|---|---|---|"
status=0
for p in views pts definition obj gltf modes; do
  target/debug/fuzz "$p" "$seconds" "$seed" || status=1
done
# The app's project file, through its own test.
FUZZ_SECONDS=$seconds cargo test --quiet -p face-app --test project_fuzz -- --nocapture 2>/dev/null \
  | grep '^| project' || status=1
exit $status
