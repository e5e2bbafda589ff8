#!/usr/bin/env bash
# Fuzzes bodykit's file readers with cargo-fuzz (nightly + libFuzzer; no sanitizer, see below):
#   fuzz/run.sh [TARGET...]        (default: every target; FUZZ_SECONDS per target, 600;
#                                   BODYKIT: a built bodykit binary, else it is built)
# Each target starts from its committed corpus (testdata/fuzz/corpus/<target>) plus seeds made
# from the repository's real files (and ../shared's captures when that folder is beside the
# clone); afterwards the corpus is minimised back into testdata/fuzz/corpus/<target> and every
# crash is copied to testdata/fuzz/regressions/<target>, where tests/tests/fuzz_replay.rs replays
# both on stable in CI. An RSS over 2 GB counts as a crash (tests/tests/reader_memory.rs bounds
# every reader's allocations).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
seconds=${FUZZ_SECONDS:-600}
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(c3d pickle npz compact marker_layout camera_json)
command -v cargo-fuzz >/dev/null || cargo install --locked cargo-fuzz
rustup toolchain list | grep -q nightly || rustup toolchain install nightly --profile minimal

# seed TARGET: real files of the target's format, cut to at most 64 kB (libFuzzer's -max_len).
seed() {
  local dir=fuzz/seeds/$1
  rm -rf "$dir" && mkdir -p "$dir"
  case $1 in
    c3d) files=(testdata/mocap/*.[cC]3[dD]); [ -d ../shared/mocap ] && mapfile -t -O ${#files[@]} files < <(find ../shared/mocap -iname '*.c3d') ;;
    pickle) files=(testdata/smpl/pickles/*.pkl) ;;
    # Zip archives end in their directory: only whole ones (under 64 kB) are seeds.
    npz) files=(testdata/smpl/npy_layouts/*.npz testdata/smpl/pickles/tiny_arrays.npz testdata/smpl/smplx_ref.npz)
      "${BODYKIT:-target/debug/bodykit}" model convert testdata/smpl/pickles/plain_p5.pkl -o "$dir/plain_p5.npz" >/dev/null ;;
    compact)
      local bodykit=${BODYKIT:-target/debug/bodykit}
      [ -n "${BODYKIT:-}" ] || cargo build -q -p bodykit-cli
      files=()
      for m in testdata/smpl/pickles/plain_p5.pkl testdata/smpl/pickles/chumpy_p2.pkl testdata/smpl/synth_smplh.npz; do
        "$bodykit" model convert "$m" -o "$dir/$(basename "$m").bkm" >/dev/null
      done ;;
    marker_layout) files=(testdata/markersets/*.json crates/mosh/data/cmu41_*.json crates/mosh/data/ext67_default.json) ;;
    camera_json)
      # The RGB-D pair `rgbd-synthetic` writes and the one-camera example of `render --help`.
      local bodykit=${BODYKIT:-target/debug/bodykit}
      [ -n "${BODYKIT:-}" ] || cargo build -q -p bodykit-cli
      "$bodykit" rgbd-synthetic -o "$dir/synth" --subjects 2 --rasterizer cpu >/dev/null
      files=("$dir"/synth/subject_*/CAM.json)
      for f in "${files[@]}"; do cp "$f" "$dir/$(basename "$(dirname "$f")")_CAM.json"; done
      rm -rf "$dir/synth"; files=()
      "$bodykit" render --help | sed -n '/^ *{/,/^ *}/p' > "$dir/render_camera.json" ;;
  esac
  for f in "${files[@]}"; do
    [ -f "$f" ] && head -c 65536 "$f" > "$dir/$(basename "$f")"
  done
  # Hex-encoded inputs of the hostile pickle fixtures (malicious globals, rare opcodes).
  if [ "$1" = pickle ]; then
    python3 - "$dir" testdata/smpl/pickles/*.json <<'PY'
import json, sys, pathlib
out = pathlib.Path(sys.argv[1])
for name in sys.argv[2:]:
    cases = json.load(open(name))
    for i, case in enumerate(cases if isinstance(cases, list) else [cases]):
        if "hex" in case:
            (out / f"{pathlib.Path(name).stem}_{i}.pkl").write_bytes(bytes.fromhex(case["hex"]))
PY
  fi
}

# No sanitizer: the readers are safe Rust, and without ASan the builds and runs are several times
# faster on small machines; debug assertions (overflow checks) stay on. Build failures stop here,
# not as a "crash" below.
fuzz=(cargo +nightly fuzz)
host=$(rustc -vV | sed -n 's/^host: //p')
(cd fuzz && "${fuzz[@]}" build -s none)
for t in "${targets[@]}"; do
  seed "$t"
  corpus=testdata/fuzz/corpus/$t work=fuzz/work/$t crashes=testdata/fuzz/regressions/$t
  mkdir -p "$corpus" "$work" fuzz/artifacts/$t
  cp -n "$corpus"/* fuzz/seeds/$t/* "$work"/ 2>/dev/null || true
  echo "== $t: $(ls "$work" | wc -l) inputs, $seconds s"
  (cd fuzz && "${fuzz[@]}" run -s none "$t" "../$work" -- -max_total_time="$seconds" \
      -max_len=65536 -rss_limit_mb=2048 -timeout=20 \
      -artifact_prefix="artifacts/$t/" -print_final_stats=1) || echo "== $t: stopped on a crash"
  # Minimise by set cover (fewer and smaller files than cargo fuzz cmin's greedy merge): the
  # committed corpus keeps every feature the run found.
  rm -rf "$corpus.new" && mkdir -p "$corpus.new"
  "fuzz/target/$host/release/$t" -set_cover_merge=1 -max_len=65536 "$corpus.new" "$work" >/dev/null 2>&1
  rm -rf "$corpus" && mv "$corpus.new" "$corpus"
  if compgen -G "fuzz/artifacts/$t/*" >/dev/null; then
    mkdir -p "$crashes" && cp fuzz/artifacts/$t/* "$crashes"/
    echo "== $t: crashes copied to $crashes"
  fi
  echo "== $t: corpus $(ls "$corpus" | wc -l) inputs, $(du -sh "$corpus" | cut -f1)"
done
