#!/usr/bin/env bash
# The project's checks: formatting, lints, the README's test command, the
# app in a real X window, the Khronos glTF validator on a produced GLB where
# npm can install it, and Blender's import of it.
set -euo pipefail
cd "$(dirname "$0")/.."
# Each stage's heading says how long the checks have run (CI's time budget).
stage() { echo "== $* (at ${SECONDS}s)"; }

stage "cargo fmt --check"
cargo fmt --all --check

stage "cargo clippy -D warnings"
cargo clippy --workspace --all-targets --locked -- -D warnings

stage "cargo doc -D warnings"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked

stage "cargo package face-core (with faceadapt-assets, the head it embeds)"
cargo package --no-verify --locked -p faceadapt-assets -p face-core

stage "cargo test --workspace (the README's test command)"
cargo test --workspace
# The binaries the tests built (a `cargo run -p` would rebuild with other features).
test -x target/debug/face-cli && test -x target/debug/face-app

stage "face-app in a real window (Xvfb, xdotool)"
if command -v Xvfb >/dev/null && command -v xdotool >/dev/null && command -v import >/dev/null; then
  bash scripts/app-smoke.sh "$(mktemp -d)"
else
  echo "skipped: Xvfb, xdotool or ImageMagick is missing (.ci/run installs them)"
fi

stage "glTF validator on the example heads (the paper's rig; two phone photos, cameras estimated)"
out=$(mktemp -d)
target/debug/face-cli adapt --views assets/examples/person-1/views.json --out "$out/head.glb"
target/debug/face-cli adapt --views assets/examples/phone-1/views.json --out "$out/phone.glb"
if command -v npm >/dev/null && npm install --silent --prefix "$out/npm" gltf-validator@2.0.0-dev.3.10 >/dev/null 2>&1; then
  NODE_PATH="$out/npm/node_modules" node scripts/validate-gltf.js "$out/head.glb"
  NODE_PATH="$out/npm/node_modules" node scripts/validate-gltf.js "$out/phone.glb"
else
  echo "skipped: npm could not install gltf-validator here"
fi
if command -v blender >/dev/null || { [ "$(id -u)" = 0 ] && timeout 300 apt-get update -qq >/dev/null 2>&1 && DEBIAN_FRONTEND=noninteractive timeout 600 apt-get install -y -qq --no-install-recommends blender python3-numpy >/dev/null 2>&1; }; then
  stage "Blender import of the example head"
  for glb in head phone; do
    blender -b --python-exit-code 1 --python scripts/blender-check.py -- "$out/$glb.glb" 2>&1 | grep '^blender:'
    test "${PIPESTATUS[0]}" -eq 0
  done
else
  echo "skipped: Blender could not be installed here"
fi
rm -rf "$out"
stage "done"
