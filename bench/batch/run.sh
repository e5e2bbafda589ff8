#!/usr/bin/env bash
# Throughput of `bodykit batch` (issue #20) on a synthetic archive: one process, --jobs 2 and,
# when SLURM_CONF names a running cluster, `submit --slurm`. See README.md.
# Usage: bench/batch/run.sh [DIR]
#   env: SUBJECTS=5 TRIALS=20 FRAMES=120 BODYKIT=... SLURM_CONF=... MAX_TASKS=1000
set -euo pipefail
DIR=${1:-${TMPDIR:-/tmp}/bodykit-bench-batch}
SUBJECTS=${SUBJECTS:-5}
TRIALS=${TRIALS:-20}
FRAMES=${FRAMES:-120}
MAX_TASKS=${MAX_TASKS:-1000}
BODYKIT=$(realpath "${BODYKIT:-${CARGO_TARGET_DIR:-target}/release/bodykit}")
OPTS=(--gender neutral)

rm -rf "$DIR"
mkdir -p "$DIR"
"$BODYKIT" batch synthetic "$DIR/in" --subjects "$SUBJECTS" --trials "$TRIALS" --frames "$FRAMES"

# One row: wall seconds of a finished batch in $2, named $1.
row() {
    python3 - "$1" "$2" "$3" <<'PY'
import json, sys, pathlib
name, out, wall = sys.argv[1], pathlib.Path(sys.argv[2]), float(sys.argv[3])
index = json.loads((out / "batch.json").read_text())
trials = index["trials"]
frames = sum(t["frames"] or 0 for t in trials)
stage1 = [json.loads(p.read_text())["seconds"] for p in out.rglob("shape.done.json")]
stage2 = [t["seconds"] for t in trials if t["seconds"] is not None]
print(f"| {name} | {index['done']}/{len(trials)} | {wall:.1f} s | {3600 * index['done'] / wall:,.0f} "
      f"| {frames / wall:,.0f} | {sum(stage1) / max(len(stage1), 1):.2f} s | "
      f"{sum(stage2) / max(len(stage2), 1):.3f} s |")
PY
}

echo "| run | done | wall | trials/hour | frames/s | stage I per subject | stage II per trial |"
echo "|---|---|---|---|---|---|---|"
for jobs in 1 2; do
    start=$(date +%s.%N)
    "$BODYKIT" batch run "$DIR/in" -o "$DIR/out-jobs$jobs" "${OPTS[@]}" --jobs "$jobs" 2> "$DIR/log-jobs$jobs.txt" >/dev/null
    end=$(date +%s.%N)
    row "--jobs $jobs" "$DIR/out-jobs$jobs" "$(echo "$end - $start" | bc)"
done

if [ -n "${SLURM_CONF:-}" ]; then
    start=$(date +%s.%N)
    "$BODYKIT" batch submit "$DIR/in" -o "$DIR/out-slurm" "${OPTS[@]}" --slurm --max-tasks "$MAX_TASKS" > "$DIR/log-slurm.txt"
    # The queue empties when both arrays ended; poll it once a second.
    while [ -n "$(squeue --noheader --format=%i)" ]; do sleep 1; done
    end=$(date +%s.%N)
    "$BODYKIT" batch status "$DIR/in" -o "$DIR/out-slurm" "${OPTS[@]}" >> "$DIR/log-slurm.txt"
    row "submit --slurm --max-tasks $MAX_TASKS" "$DIR/out-slurm" "$(echo "$end - $start" | bc)"
fi
