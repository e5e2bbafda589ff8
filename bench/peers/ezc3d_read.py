"""bodykit's C3D reader against ezc3d on the same synthetic file, in one run.

Runs the criterion bench `c3d_read` (which writes the file with bodykit's writer and times
`C3d::read`), then times `ezc3d.c3d(path)` on that file and prints the ratio. 65535 frames of
50 markers by default: ezc3d 1.7.2 cannot read longer files (it requires an integer
POINT:FRAMES). Makes `.venv-ezc3d` beside itself. Usage: python3 bench/peers/ezc3d_read.py [frames]
"""
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
VENV = os.path.join(HERE, ".venv-ezc3d")

if sys.prefix != VENV:
    if not os.path.exists(VENV):
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
        subprocess.check_call([os.path.join(VENV, "bin", "pip"), "install", "-q", "ezc3d==1.7.2", "numpy"])
    python = os.path.join(VENV, "bin", "python")
    os.execv(python, [python, __file__] + sys.argv[1:])

import ezc3d  # noqa: E402
import numpy as np  # noqa: E402

frames = int(sys.argv[1]) if len(sys.argv) > 1 else 65535
path = os.path.join(tempfile.gettempdir(), f"bodykit-ezc3d-bench-{frames}.c3d")
env = dict(os.environ, BODYKIT_C3D_BENCH_FILE=path, BODYKIT_C3D_BENCH_FRAMES=str(frames))
subprocess.check_call(
    ["cargo", "bench", "-p", "bodykit-benches", "--bench", "c3d_read", "--", "--noplot"],
    cwd=ROOT, env=env,
)
target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
estimates = os.path.join(target, "criterion", "c3d_read", f"50_markers_{frames}_frames", "new", "estimates.json")
with open(estimates) as f:
    bodykit_s = json.load(f)["median"]["point_estimate"] * 1e-9

times = []
for _ in range(3):
    t0 = time.perf_counter()
    c3d = ezc3d.c3d(path)
    times.append(time.perf_counter() - t0)
points = c3d["data"]["points"]
assert points.shape == (4, 50, frames), points.shape
ezc3d_s = min(times)
size = os.path.getsize(path) / 2**20
print(f"file: {path} ({size:.0f} MiB, 50 markers x {frames} frames, {np.isnan(points[0]).mean():.1%} missing)")
print(f"bodykit C3d::read (criterion median): {bodykit_s * 1e3:.1f} ms")
print(f"ezc3d.c3d (best of 3):               {ezc3d_s * 1e3:.1f} ms")
print(f"ezc3d / bodykit: {ezc3d_s / bodykit_s:.1f}x")
