"""bodykit: statistical human body models (SMPL, SMPL+H, SMPL-X), MoSh and C3D from Python, on
numpy arrays.

- :class:`BodyModel`: pose an SMPL, SMPL+H or SMPL-X model with smplx's keywords (hands, face,
  expression), batched, float32/float64;
  faces, joint names, analytic Jacobians (dense or scipy.sparse), OBJ/PLY/glTF export;
- :func:`mosh`: MoSh a C3D file or marker arrays into the AMASS layout;
- :mod:`bodykit.c3d`: ``read(path)`` a C3D file;
- :func:`measure`, :func:`fit_rgbd`: body measurements; shape from colour + depth images;
- :mod:`bodykit.torch`: a ``torch.nn.Module`` with bodykit's analytic backward (imports torch).

Every error is a :class:`bodykit.Error` subclass carrying the Rust error's message.
"""

from bodykit import c3d
from bodykit._errors import C3dError, Error, FitError, ModelError, MoshError, ParameterError
from bodykit.body_model import BodyModel, Jacobian, ModelOutput
from bodykit.fit import fit_rgbd, measure
from bodykit.mosh import mosh

__all__ = [
    "BodyModel", "ModelOutput", "Jacobian", "mosh", "measure", "fit_rgbd", "c3d",
    "Error", "ParameterError", "ModelError", "C3dError", "MoshError", "FitError",
]


def __getattr__(name):
    # `bodykit.torch` imports torch, so only when asked for.
    if name == "torch":
        import importlib

        return importlib.import_module("bodykit.torch")
    raise AttributeError(f"module 'bodykit' has no attribute {name!r}")
