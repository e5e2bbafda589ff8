#!/usr/bin/env bash
# Issue #18's renovation check: every benchmark of the BENCHMARKS files, run side by side with the
# pre-renovation code, one table `quantity | old | new | new/old`. See README.md.
# Usage: bench/renovation/run.sh [OLD] [NEW]
#   OLD, NEW: checkouts (default: a worktree of b1bec38, the last commit before the renovation,
#   made in .renovation-old/ on first use, and the repository holding this script), each built in
#   release in its own target/ (what is built is skipped by cargo).
#   env: WORK=dir for outputs (default a fresh /tmp/bodykit-renovation.*), ROUNDS=2 (runs per
#   version of each measurement, alternating old, new, old, new), SUBJECTS20=1 (0 skips the
#   20-subject cmu41 run, one run per version).
set -euo pipefail
NEW=$(cd "${2:-$(dirname "$0")/../..}" && pwd)
if [ -z "${1:-}" ] && [ ! -d "$NEW/.renovation-old" ]; then
    git -C "$NEW" worktree add --detach "$NEW/.renovation-old" b1bec38 >&2
fi
OLD=$(cd "${1:-$NEW/.renovation-old}" && pwd)
WORK=${WORK:-$(mktemp -d /tmp/bodykit-renovation.XXXXXX)}
ROUNDS=${ROUNDS:-2}
SUBJECTS20=${SUBJECTS20:-1}
HOLDOUT=LUPA,RUPA,LTHI,RTHI,T10
mkdir -p "$WORK"
RESULTS=$WORK/results.tsv # kind (acc|time), quantity, version, value
LOADS=$WORK/loads.txt
: >"$RESULTS"
: >"$LOADS"
unset CARGO_TARGET_DIR # each checkout builds into its own target/

checkout() { if [ "$1" = old ]; then echo "$OLD"; else echo "$NEW"; fi; }
bodykit() { "$(checkout "$1")/target/release/bodykit" "${@:2}"; }
record() { printf '%s\t%s\t%s\t%s\n' "$1" "$2" "$3" "$4" >>"$RESULTS"; }
load() { echo "$1: $(uptime | sed 's/.*load average/load average/')" | tee -a "$LOADS" >&2; }
log() { echo "[$(date -u +%H:%M:%S)] $*" >&2; }

# `each BLOCK FN ARGS`: FN VERSION ROUND ARGS for ROUNDS rounds of old then new, the load before
# and after.
each() {
    local block=$1 fn=$2 r v
    shift 2
    load "$block, before"
    for r in $(seq "$ROUNDS"); do
        for v in old new; do
            log "$block: $v, round $r"
            "$fn" "$v" "$r" "$@"
        done
    done
    load "$block, after"
}

build() {
    log "building $1 in release"
    (cd "$1" && nice cargo build --release --locked -p bodykit-cli &&
        nice cargo bench --locked -p bodykit-benches --no-run --bench smpl_forward --bench dr_render &&
        nice cargo test --release --locked -p bodykit-train --test pose_training --no-run) \
        >"$WORK/build-$(basename "$1").log" 2>&1
}

# `from_json FILE VERSION PREFIX KIND:NAME:FILTER...`: records "PREFIX: NAME", jq FILTER of FILE.
from_json() {
    local file=$1 v=$2 q=$3 spec kind name filter
    for spec in "${@:4}"; do
        IFS=: read -r kind name filter <<<"$spec"
        record "$kind" "$q: $name" "$v" "$(jq -r "$filter" "$file")"
    done
}

# MoSh on synthetic subjects (report JSON of `mosh-synthetic -o`; the keys are the same in both).
mosh_synthetic() {
    local v=$1 r=$2 set=$3 n=$4 out
    out=$WORK/mosh-synthetic-$set-$n-$v-$r
    bodykit "$v" mosh-synthetic --markerset "$set" --subjects "$n" -o "$out.json" >"$out.txt"
    from_json "$out.json" "$v" "MoSh synthetic $set, $n subjects" \
        "acc:shape mm:.mean.shape_v2v_mm" \
        "acc:shape per subject mm:[.subjects[].shape_v2v_mm * 100 | round / 100 | tostring] | join(\" / \")" \
        "acc:per frame mm:.mean.per_frame_v2v_mm" \
        "acc:observed mm:.mean.observed_mm" "acc:held out mm:.mean.heldout_mm" \
        "time:stage I s:.mean.stage1_s" "time:stage II frames/s:.mean.stage2_frames_per_s"
}

# MoSh on CMU 85_02 with five markers held out (`--report`).
mosh_cmu() {
    local v=$1 r=$2 tag=$3 out
    out=$WORK/mosh-cmu-$tag-$v-$r
    bodykit "$v" mosh "$(checkout "$v")/testdata/mocap/cmu_85_02.c3d" --gender neutral \
        --holdout "$HOLDOUT" "${@:4}" -o "$out.npz" --report "$out.json" 2>"$out.txt"
    from_json "$out.json" "$v" "MoSh CMU 85_02, $tag" \
        "acc:observed cm:.observed_error_cm" "acc:held out cm:.heldout_error_cm" \
        "acc:suspect labels:.suspect_labels | length" \
        "time:stage I s:.timings_s.stage1" "time:stage II frames/s:.frames_per_s"
}

# The RGB-D benchmark, seeds 1-5 (bench/rgbd/run.sh of the same checkout, its evaluation JSON).
rgbd() {
    local v=$1 r=$2 out m
    out=$WORK/rgbd-$v-$r
    (cd "$(checkout "$v")" && BODYKIT=$(checkout "$v")/target/release/bodykit SUBJECTS=5 SEED=1 \
        bench/rgbd/run.sh "$out") >"$out.txt" 2>&1
    local specs=("acc:shape v2v mm:.mean_shape_v2v_mm" "acc:posed v2v mm:.mean_posed_v2v_mm")
    for m in $(jq -r '.rmse_cm[][0]' "$out/report.json"); do
        specs+=("acc:$m RMSE cm:.rmse_cm[] | select(.[0] == \"$m\") | .[1]")
    done
    from_json "$out/report.json" "$v" "RGB-D seeds 1-5" "${specs[@]}" "time:fit s (mean):.mean_fit_s"
}

# Pose training's test (one test at a time, so that its timing is its own): every number it
# prints, named by the text before it.
training() {
    local v=$1 r=$2 out
    out=$WORK/training-$v-$r.txt
    (cd "$(checkout "$v")" && cargo test --release --locked -q -p bodykit-train \
        --test pose_training -- --nocapture --test-threads=1) >"$out" 2>&1
    training_numbers <"$out" | while IFS=$'\t' read -r kind q value; do
        record "$kind" "training: $q" "$v" "$value"
    done
}

# `kind \t name \t value` of the numbers in pose_training's report lines, each found by the text
# before it.
training_numbers() {
    awk '
    function after(key,    i, t) {
        i = index($0, key); if (!i) return "?"
        t = substr($0, i + length(key)); match(t, /^ *[0-9.][0-9.eE+-]*/); t = substr(t, RSTART, RLENGTH)
        gsub(/ /, "", t); return t
    }
    function acc(name, key) { print "acc\t" set ": " name "\t" after(key) }
    /^  round [0-9]+:/ { total = after("total:") }
    / vertices, .* subjects x .* poses/ { set = $1 " v, " $3 " x " $6; print "time\t" set ": trained in s\t" after("trained in")
        print "acc\t" set ": last round energy\t" total }
    /^  held-out mean vertex error/ { acc("held out learned mm", "learned"); acc("held out initial mm", "J_I)"); acc("held out truth model mm", "truth model") }
    /^  training subjects vs truth/ { acc("rest templates mm", "templates"); acc("joints mm", "joints") }
    /^  blend weights mean/ { acc("weights L1 learned", "learned"); acc("weights L1 initial", "initial") }
    /^  pose blend shapes ‖/ { acc("pose blend shapes, relative error", "‖P*‖:") }
    /^  joint regressor on/ { acc("regressor learned mm", "learned"); acc("regressor initial mm", "initial") }
    /edge objective, mean joint/ { sub(/.*error: /, ""); gsub(/°/, ""); print "acc\tedge objective joint / root deg\t" $0 }
    '
}

# `name \t ms|per_s \t median` of criterion's report lines (`time: [lo median hi]`, or
# `thrpt:` where the bench has a throughput; the `change:` lines, in %, are skipped).
criterion_medians() {
    awk '
    function scale(u) { return u == "ns" ? 1e-6 : (u == "µs" || u == "us") ? 1e-3 : u == "ms" ? 1 : u == "s" ? 1e3 : 0 }
    function rate(u) { return u ~ /^K/ ? 1e3 : u ~ /^M/ ? 1e6 : u ~ /^G/ ? 1e9 : 1 }
    function flush() { if (pending != "") print pending; pending = "" }
    function median() { split(substr($0, index($0, "[") + 1), a, " ") }
    /^[^ ]/ && !/time:/ { flush(); name = $1 }
    /time:/ && !/%/ { flush(); pre = substr($0, 1, index($0, "time:") - 1); gsub(/ /, "", pre); if (pre != "") name = pre
        median(); pending = name "\tms\t" a[3] * scale(a[4]) }
    /thrpt:/ && !/%/ { median(); pending = name "\tper_s\t" a[3] * rate(a[4]) }
    END { flush() }
    '
}

# A criterion bench of bodykit-benches, `--warm-up-time 1 --measurement-time 3`; the bench names
# are the same in both versions.
criterion() {
    local v=$1 r=$2 bench=$3 out
    out=$WORK/$bench-$v-$r.txt
    (cd "$(checkout "$v")" && cargo bench --locked -q -p bodykit-benches --bench "$bench" -- \
        --warm-up-time 1 --measurement-time 3 "${@:4}") >"$out" 2>"$out.err"
    criterion_medians <"$out" | while IFS=$'\t' read -r name unit value; do
        case $unit in
        per_s) record time "$name: bodies/s" "$v" "$value" ;;
        ms) record time "$name: ms" "$v" "$value" ;;
        esac
    done
}

# The table: one row per quantity, each version's runs (one value when they agree), the ratio of
# the means; `identical` when every run of both versions gave the same number (6 digits shown,
# 9 where they differ).
table() {
    awk -F'\t' '
    !($2 in kind) { order[++n] = $2; kind[$2] = $1 }
    { if (($2, $3) in val) val[$2, $3] = val[$2, $3] SUBSEP $4; else val[$2, $3] = $4 }
    function show(q, s, f,    a, k, i, out, same) {
        k = split(s, a, SUBSEP); same = 1
        for (i = 2; i <= k; i++) if (a[i] != a[1]) same = 0
        if (same) return a[1] ~ /^-?[0-9.eE+-]+$/ ? sprintf(f, a[1]) : a[1]
        out = ""
        for (i = 1; i <= k; i++) out = out (i > 1 ? ", " : "") (a[i] ~ /^-?[0-9.eE+-]+$/ ? sprintf(f, a[i]) : a[i])
        return out
    }
    function mean(s,    a, k, i, t) { k = split(s, a, SUBSEP); t = 0; for (i = 1; i <= k; i++) t += a[i]; return t / k }
    function ratio(q, o, w,    a, b, k, i, same) {
        k = split(o SUBSEP w, a, SUBSEP); same = 1
        for (i = 2; i <= k; i++) if (a[i] != a[1]) same = 0
        if (kind[q] == "acc" && same) return "identical"
        if (o !~ /^-?[0-9.eE+-]+(\034-?[0-9.eE+-]+)*$/) return "differs"
        if (mean(o) == 0) return "-"
        return sprintf(kind[q] == "acc" ? "%.6f" : "%.3f", mean(w) / mean(o))
    }
    END {
        print "| quantity | old | new | new/old |"; print "|---|---|---|---|"
        for (i = 1; i <= n; i++) { q = order[i]; r = ratio(q, val[q, "old"], val[q, "new"])
            f = kind[q] == "time" ? "%.4g" : r == "identical" ? "%.6g" : "%.9g"
            printf "| %s | %s | %s | %s |\n", q, show(q, val[q, "old"], f), show(q, val[q, "new"], f), r }
    }' "$RESULTS"
}

start=$SECONDS
log "old $OLD ($(git -C "$OLD" rev-parse --short HEAD)), new $NEW ($(git -C "$NEW" rev-parse --short HEAD)), outputs in $WORK"
build "$OLD"
build "$NEW"
built=$((SECONDS - start))
log "built in $built s"

each "MoSh synthetic cmu41 x5" mosh_synthetic cmu41 5
each "MoSh synthetic ext67 x5" mosh_synthetic ext67 5
if [ "$SUBJECTS20" != 0 ]; then
    ROUNDS=1 each "MoSh synthetic cmu41 x20" mosh_synthetic cmu41 20
fi
each "MoSh CMU 85_02" mosh_cmu pose
each "MoSh CMU 85_02 soft tissue" mosh_cmu "soft tissue" --soft-tissue
each "RGB-D" rgbd
each "pose training" training
each "smpl_forward" criterion smpl_forward
each "dr_render body_26k 640x480" criterion dr_render 'body_26k/.*/640x480'

{
    echo "old: $OLD at $(git -C "$OLD" rev-parse --short HEAD); new: $NEW at $(git -C "$NEW" rev-parse --short HEAD)"
    echo
    table
    echo
    cat "$LOADS"
    echo
    echo "wall time $((SECONDS - start)) s, of which builds $built s; outputs in $WORK"
} | tee "$WORK/table.md"
