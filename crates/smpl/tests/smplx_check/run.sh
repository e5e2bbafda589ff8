#!/usr/bin/env bash
# External check of `bodykit model convert -o SMPL_*.pkl` with the real smplx: creates a venv
# here (.venv: numpy, scipy, smplx and the torch it needs, from PyPI; large, once), then runs
# the CLI test that converts the default model (also with --betas 10) and the real-chumpy
# fixture and compares smplx's forward pass with bodykit's. Plain `cargo test` lists that test as
# ignored, so it does not depend on the venv; run without one, it fails saying so.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
if [ ! -x "$here/.venv/bin/python" ] || ! "$here/.venv/bin/python" -c "import smplx, torch, scipy" 2>/dev/null; then
    python3 -m venv "$here/.venv"
    "$here/.venv/bin/pip" install -q numpy scipy smplx
fi
cd "$here/../../../.."
SMPLX_PYTHON="$here/.venv/bin/python" cargo test -p bodykit-cli --test smplx_pkl -- --ignored --nocapture
