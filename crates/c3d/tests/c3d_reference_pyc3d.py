"""Second independent reference for the C3D files ezc3d 1.7.2 misreads.

ezc3d drops the 6 analog words per frame of c3dorg_Sample28_dynamic.C3D (its ANALOG group has
no RATE), so from frame 1 on it reads the points at the wrong stride. The `c3d` package from
PyPI reads the header's analog count; this script records its reading in the same layout as
testdata/mocap/reference_ezc3d.json. Run: python3 c3d_reference_pyc3d.py (makes .venv beside it).
"""
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv-pyc3d")
FILES = ["c3dorg_Sample28_dynamic.C3D"]

if sys.prefix != VENV:
    if not os.path.exists(VENV):
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
        subprocess.check_call([os.path.join(VENV, "bin", "pip"), "install", "-q", "c3d==0.6.0", "numpy"])
    os.execv(os.path.join(VENV, "bin", "python"), [os.path.join(VENV, "bin", "python"), __file__])

import c3d  # noqa: E402
import numpy as np  # noqa: E402

MOCAP = os.path.join(HERE, "..", "..", "..", "testdata", "mocap")
out = []
for name in FILES:
    # These files' POINT:UNITS are mm (or empty, which means mm).
    with open(os.path.join(MOCAP, name), "rb") as f:
        reader = c3d.Reader(f)
        points = np.array([p for _, p, _ in reader.read_frames()])
    n = len(points)
    frames = {}
    for t in (0, n // 2, n - 1):
        frames[str(t)] = [
            None if p[3] < 0 else [round(float(c) * 1e-3, 7) for c in p[:3]] for p in points[t]
        ]
    out.append({
        "file": name,
        "reader": "c3d " + c3d.__version__,
        "n_frames": n,
        "invalid_fraction": float((points[:, :, 3] < 0).mean()),
        "sample_frames_m": frames,
    })
with open(os.path.join(HERE, "c3d_reference_pyc3d.json"), "w") as f:
    json.dump(out, f, indent=1)
