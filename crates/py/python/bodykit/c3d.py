"""Reading C3D motion-capture files (any vendor; Intel, DEC or MIPS; float or integer points)."""

import os

from bodykit import _native


def read(path):
    """Reads the C3D file ``path``.

    Returns a dict:

    - ``points``: (T, N, 3) float64 positions in metres, NaN where a sample is missing;
    - ``labels``, ``descriptions``, ``kinds`` (``"marker"``, ``"angle"``, ...): one per point;
    - ``rate`` (frames per second), ``units`` (``"m"``), ``file_units`` (POINT:UNITS as stored),
      ``first_frame`` (0-based), ``declared_frames``;
    - ``analog``: ``{"labels", "units", "rate"}`` of the analog channels (their samples are not
      read);
    - ``events``: ``{"labels", "contexts", "times"}``, times in seconds;
    - ``parameters``: ``{group: {name: values}}``, every parameter flattened to a list, as
      ezc3d's ``c3d["parameters"][group][name]["value"]`` holds it;
    - ``warnings``: what was read with a repair (e.g. a label that is not UTF-8).

    Raises :class:`bodykit.C3dError` naming the file and what is wrong with it.
    """
    return _native.read_c3d(os.fspath(path))
