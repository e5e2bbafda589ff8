"""MoSh from Python: body shape, pose and soft tissue from labelled mocap markers, run exactly
as ``bodykit mosh`` runs it."""

import json
import os
import tempfile

import numpy as np

from bodykit import _native
from bodykit._arrays import as_float_array
from bodykit._errors import ParameterError
from bodykit._progress import Reporter


def mosh(c3d_or_markers, markerset=None, model="default", gender="auto", holdout=(),
         soft_tissue=False, frames=None, shape_frames=None, labels=None, rate=None, progress=True):
    """Fits a body to a capture with MoSh (Loper et al. 2014) and returns the AMASS layout.

    ``c3d_or_markers``: a C3D path; the dict :func:`bodykit.c3d.read` returns; or a
    (T, M, 3) array of marker positions in metres (NaN where missing) with ``labels`` (M) and
    ``rate`` (Hz).

    - ``markerset``: ``"cmu41"``, ``"ext67"``, ``"cmu41-smpl"`` or a moshpp JSON layout (default:
      the model's CMU 41-marker set);
    - ``model``: ``"default"`` or an SMPL file; ``gender``: ``"auto"`` (fit neutral, classify,
      refit), ``"neutral"``, ``"female"`` or ``"male"`` (built-in model only);
    - ``holdout``: labels not fitted, only measured; ``soft_tissue``: per-frame β_t;
    - ``frames``: ``"A:B"`` 0-based range; ``shape_frames``: stage I frames (default 12);
    - ``progress``: ``True`` (tqdm bar, or stderr lines), ``False``, or a callable that gets
      each log line.

    Returns a dict with the AMASS-style arrays (``poses`` (T, 3K), ``trans`` (T, 3),
    ``betas``, ``gender``, ``mocap_framerate``, ``markers_latent``, ``marker_data``,
    ``markers_sim``, labels, and ``betas_t`` with soft tissue) and ``report``, the errors and
    timings of ``bodykit mosh --report``. The GIL is released while it runs, and Ctrl-C
    raises KeyboardInterrupt at once.
    """
    source = {}
    if isinstance(c3d_or_markers, dict):
        labels = c3d_or_markers["labels"] if labels is None else labels
        rate = c3d_or_markers["rate"] if rate is None else rate
        c3d_or_markers = c3d_or_markers["points"]
    if isinstance(c3d_or_markers, (str, os.PathLike)):
        if labels is not None or rate is not None:
            raise ParameterError("labels and rate come from the C3D file: give them only with arrays")
        source["c3d"] = os.fspath(c3d_or_markers)
    else:
        if labels is None or rate is None:
            raise ParameterError("marker arrays need labels (one per marker) and rate (Hz)")
        source.update(markers=as_float_array("markers", c3d_or_markers), labels=list(labels),
                      rate=float(rate))
    with tempfile.TemporaryDirectory(prefix="bodykit-mosh-") as tmp, Reporter(progress, "mosh") as shown:
        npz = os.path.join(tmp, "mosh.npz")
        report = _native.mosh(
            npz, None, markerset=markerset, model=os.fspath(model), gender=gender,
            holdout=list(holdout), soft_tissue=soft_tissue, frames=frames,
            shape_frames=shape_frames, progress=shown.line, **source,
        )
        with np.load(npz) as data:
            result = {k: data[k] for k in data.files}
    result["gender"] = str(result["gender"])
    result["mocap_framerate"] = float(result["mocap_framerate"])
    result["report"] = json.loads(report)
    return result
