#!/usr/bin/env bash
# External checks of bodykit's glTF export: installs the Khronos glTF-Validator and three.js
# (npm, into node_modules here) and Blender 3.4 + numpy (Debian packages), then runs the Rust
# test that exports synthetic bodies (SMPL's Y-up axes, and a MoSh-style Z-up capture with
# sparse morph targets) and checks them with all three. Plain `cargo test` lists those tests
# as ignored (it needs none of the tools); run without a tool, a test fails naming it. Then
# demo_check.sh checks `bodykit demo`'s mosh.glb the same way with the bodykit built here.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
cd "$here"
if [ ! -d node_modules/gltf-validator ] || [ ! -d node_modules/three ]; then
    npm ci --no-audit --no-fund
fi
if ! command -v blender >/dev/null; then
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends blender python3-numpy
fi
cd "$here/../../../.."
cargo test -p bodykit-smpl --test export_external -- --ignored --nocapture --test-threads 1
cargo build -q -p bodykit-cli
"$here/demo_check.sh" target/debug/bodykit
