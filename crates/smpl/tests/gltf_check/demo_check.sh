#!/usr/bin/env bash
# The real-size check of what `bodykit demo` writes (run after run.sh installed the tools):
# MoSh on a synthetic Z-up CMU-41 capture of the default model (13380 vertices, sparse pose
# correctives), then mosh.glb in the Khronos glTF-Validator, in three.js (against bodykit's
# OBJs of the same frames turned +Y up) and in Blender (against the OBJs as they are: its
# importer turns glTF's +Y back to +Z). Prints each tool's summary; the head must be above the
# foot (`head_above_foot_m` > 0) in both viewers.
#
# usage: demo_check.sh [BODYKIT] [OUT_DIR]   (default: target/debug/bodykit, a temporary dir)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bodykit="${1:-$here/../../../../target/debug/bodykit}"
out="${2:-$(mktemp -d)}"
frames=(0 40 80 119)
"$bodykit" demo --frames 120 --out "$out" | grep -E "^[0-9]\. " | cut -c1-100
for t in "${frames[@]}"; do
    "$bodykit" export --model default --params "$out/mosh.npz" --frame "$t" -o "$out/f$t.obj" >/dev/null
done
node "$here/obj_reference.mjs" "$out" 120 "${frames[@]}"
echo "mosh.glb: $(stat -c %s "$out/mosh.glb") bytes"
echo "gltf-validator: $(node "$here/validate.mjs" "$out/mosh.glb" || true)"
echo "three.js vs R·OBJ: $(node "$here/three_check.mjs" "$out/mosh.glb" "$out/reference.json")"
blender -b --factory-startup --python "$here/blender_check.py" -- "$out/mosh.glb" "$out/capture.json" 2>&1 \
    | grep '^BODYKIT_BLENDER' | sed 's/^BODYKIT_BLENDER /Blender vs OBJ: /'
