"""``BodyModel``: an SMPL-layout body model posed from numpy arrays with smplx's keywords."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Optional

import numpy as np
import numpy.typing as npt

from bodykit import _native
from bodykit._arrays import as_float_array, result_dtype
from bodykit._errors import ParameterError

#: An array argument: a numpy array, anything ``np.asarray`` takes, or ``None`` (zeros).
ArrayLike = Optional[npt.ArrayLike]
SKINNINGS = ("lbs", "dqbs")


@dataclass
class ModelOutput:
    """What a forward pass returns (smplx's field names).

    ``vertices`` (B, V, 3) and ``joints`` (B, K, 3) are posed, in metres, in the dtype of the
    inputs; the parameters are echoed as given (``None`` where not given).
    """

    vertices: np.ndarray
    joints: np.ndarray
    betas: Optional[np.ndarray] = None
    global_orient: Optional[np.ndarray] = None
    body_pose: Optional[np.ndarray] = None
    transl: Optional[np.ndarray] = None


@dataclass
class Jacobian:
    """One body's posed vertices and the Jacobian of their coordinates.

    ``vertices`` (n, 3); ``matrix`` (3n, nb + 3K + 3): row ``3i + c`` is coordinate ``c`` of
    vertex ``i``, columns are ``[betas | global_orient, body_pose | transl]`` (``columns``
    gives the slices). A ``scipy.sparse.csr_matrix`` when asked for.
    """

    vertices: np.ndarray
    matrix: object
    columns: dict


def model_name(model, gender):
    """The name ``Model.load`` takes for ``model`` and ``gender``: the built-in gendered models
    are ``default-female``/``default-male``; a file keeps its own gender."""
    model = os.fspath(model)
    if gender is None:
        return model
    if gender not in ("neutral", "female", "male"):
        raise ParameterError(f"gender {gender!r}: expected 'neutral', 'female' or 'male'")
    if model != "default":
        raise ParameterError(
            f"gender {gender!r} is for the built-in model 'default'; the file {model!r} has its own"
        )
    return "default" if gender == "neutral" else f"default-{gender}"


def _native_attribute(name, doc):
    """A read-only attribute of the native model."""
    return property(lambda self: getattr(self._native, name), doc=doc)


class BodyModel:
    """An SMPL-layout body model, posed from numpy arrays.

    ``BodyModel(model="default", gender=None, skinning="lbs", dtype=np.float32)``

    - ``model``: ``"default"`` (the embedded CC0 model), ``"default-female"``,
      ``"default-male"``, or the path of an SMPL ``.pkl``/``.npz`` file (official or smplx
      layout);
    - ``gender``: ``"neutral"``, ``"female"`` or ``"male"`` picks the built-in model's gender;
    - ``skinning``: ``"lbs"`` (linear blend skinning, as SMPL) or ``"dqbs"`` (dual quaternion);
    - ``dtype``: the output dtype when a call passes no arrays at all.

    Calling it takes smplx's keywords and shapes, batched::

        model = bodykit.BodyModel()
        out = model(betas=np.zeros((16, 10), np.float32), body_pose=np.zeros((16, 69), np.float32))
        out.vertices.shape   # (16, V, 3), float32

    Missing parameters are zeros; parameters with one row are repeated over the batch. The
    output is float64 if any input is float64, else float32. Each float input is copied once,
    into the native batch (converted to float64 on the way); the GIL is released while it runs.
    """

    def __init__(self, model: str | os.PathLike = "default", gender: str | None = None,
                 skinning: str = "lbs", dtype: type = np.float32) -> None:
        if skinning not in SKINNINGS:
            raise ParameterError(f"skinning {skinning!r}: expected 'lbs' or 'dqbs'")
        if np.dtype(dtype).type not in (np.float32, np.float64):
            raise ParameterError(f"dtype {dtype!r}: expected float32 or float64")
        self._native = _native.NativeModel(model_name(model, gender))
        self.skinning = skinning
        self.dtype = np.dtype(dtype).type

    def __repr__(self):
        n = self._native
        return (
            f"BodyModel({n.source!r}, gender={n.gender!r}, skinning={self.skinning!r}: "
            f"{n.num_vertices} vertices, {n.num_joints} joints, {n.num_betas} betas)"
        )

    faces = _native_attribute("faces", "Triangles, (F, 3) int64 vertex indices.")
    num_betas = _native_attribute("num_betas", "Number of shape coefficients the model has.")
    num_joints = _native_attribute("num_joints", "Number of joints K (24 for SMPL).")
    num_vertices = _native_attribute("num_vertices", "Number of vertices V.")
    joint_names = _native_attribute("joint_names", "One name per joint, in joint order.")
    parents = _native_attribute("parents", "Parent of each joint (-1 for the root).")
    gender = _native_attribute("gender", '``"neutral"``, ``"female"`` or ``"male"``.')
    v_template = _native_attribute("v_template", "The rest template, (V, 3) float64 metres.")

    def _arrays(self, betas, global_orient, body_pose, transl):
        """The parameters as the native calls take them: a tuple of arrays or ``None``."""
        return (
            as_float_array("betas", betas),
            as_float_array("global_orient", global_orient),
            as_float_array("body_pose", body_pose),
            as_float_array("transl", transl),
        )

    def __call__(self, betas: ArrayLike = None, global_orient: ArrayLike = None,
                 body_pose: ArrayLike = None, transl: ArrayLike = None,
                 return_verts: bool = True, pose2rot: bool = True, **unknown) -> ModelOutput:
        """Poses the model: ``betas`` (B, ≤num_betas), ``global_orient`` (B, 3) and
        ``body_pose`` (B, 3(K-1)) axis-angle radians, ``transl`` (B, 3) metres.

        Returns a :class:`ModelOutput`. ``return_verts`` is accepted for smplx's sake
        (vertices are always returned); rotation matrices (``pose2rot=False``) are not taken.
        """
        if unknown:
            raise ParameterError(
                f"unknown keyword(s) {sorted(unknown)}: an SMPL model takes betas, "
                "global_orient, body_pose and transl"
            )
        if not pose2rot:
            raise ParameterError("pose2rot=False (rotation matrices) is not supported: pass axis-angle")
        arrays = self._arrays(betas, global_orient, body_pose, transl)
        double = result_dtype(arrays, self.dtype) is np.float64
        vertices, joints = self._native.forward(arrays, self.skinning, double)
        return ModelOutput(vertices, joints, *arrays)

    forward = __call__

    def jacobian(self, betas: ArrayLike = None, global_orient: ArrayLike = None,
                 body_pose: ArrayLike = None, transl: ArrayLike = None,
                 vertices: ArrayLike = None, sparse: bool = False) -> Jacobian:
        """One body's posed vertices and their analytic LBS Jacobian (float64).

        ``vertices``: indices of the vertices wanted (all when ``None``); ``sparse=True``
        returns the matrix as a ``scipy.sparse.csr_matrix``. See :class:`Jacobian`.
        """
        arrays = self._arrays(betas, global_orient, body_pose, transl)
        sel = None if vertices is None else [int(v) for v in np.asarray(vertices).ravel()]
        verts, matrix = self._native.jacobian(arrays, sel)
        nb = 0 if arrays[0] is None else arrays[0].shape[-1]
        k3 = 3 * self.num_joints
        columns = {
            "betas": slice(0, nb),
            "global_orient": slice(nb, nb + 3),
            "body_pose": slice(nb + 3, nb + k3),
            "transl": slice(nb + k3, nb + k3 + 3),
        }
        if sparse:
            import scipy.sparse

            matrix = scipy.sparse.csr_matrix(matrix)
        return Jacobian(verts, matrix, columns)

    def export(self, path: str | os.PathLike, betas: ArrayLike = None,
               global_orient: ArrayLike = None, body_pose: ArrayLike = None,
               transl: ArrayLike = None, fps: float | None = None, frame: int | None = None,
               pose_correctives: bool = True, up: str = "auto") -> None:
        """Writes the posed bodies to ``path`` as ``bodykit export`` does: ``.obj``/``.ply``
        one frame (``frame``, default 0), ``.glb``/``.gltf`` the batch as an animation at
        ``fps`` (30 by default; static for one body or ``frame``), turned from ``up``
        (``"auto"``, ``"y"``, ``"z"``, ``"-z"``, ...) to glTF's +Y. Written atomically."""
        arrays = self._arrays(betas, global_orient, body_pose, transl)
        self._native.export(os.fspath(path), arrays, fps, frame, pose_correctives, up)

    def measure(self, betas: ArrayLike = None, global_orient: ArrayLike = None,
                body_pose: ArrayLike = None, transl: ArrayLike = None,
                rest_pose: bool = False) -> dict[str, float]:
        """Body measurements of one body in centimetres, as ``bodykit measure`` gives them:
        ``{"height", "chest", "waist", "hip", "inseam", "arm_length"}``; ``rest_pose=True``
        measures the shape in the model's rest pose (the pose arguments are then ignored)."""
        arrays = self._arrays(betas, global_orient, body_pose, transl)
        return json.loads(self._native.measure(arrays, rest_pose))
