#!/usr/bin/env bash
# The synthetic RGB-D benchmark of `bodykit fit rgbd` (issue #9, thesis Sec 4.6.1); see README.md.
# Usage: bench/rgbd/run.sh [DIR]   (env: SUBJECTS=5 SEED=1 BODYKIT=path/to/bodykit)
set -euo pipefail
DIR=${1:-bench/rgbd/data}
SUBJECTS=${SUBJECTS:-5}
SEED=${SEED:-1}
BODYKIT=${BODYKIT:-${CARGO_TARGET_DIR:-target}/release/bodykit}

"$BODYKIT" rgbd-synthetic -o "$DIR" --subjects "$SUBJECTS" --seed "$SEED"
for S in "$DIR"/subject_*; do
    views=()
    for c in "$S"/color_*.png; do
        k=${c##*color_}; k=${k%.png}
        views+=(--color "$c" --depth "$S/depth_$k.png")
    done
    start=$(date +%s.%N)
    "$BODYKIT" fit rgbd "${views[@]}" --background-depth "$S/background_depth.png" \
        --camera "$S/CAM.json" -o "$S/FIT.npz" --png "$S/panels.png" \
        --measurements "$S/measurements_fit.json" > "$S/fit_log.txt"
    end=$(date +%s.%N)
    awk -v a="$start" -v b="$end" 'BEGIN { printf "%.3f\n", b - a }' > "$S/fit_seconds.txt"
    echo "$S: fit in $(cat "$S/fit_seconds.txt") s"
done
"$BODYKIT" rgbd-synthetic --evaluate "$DIR" --report "$DIR/report.json"
