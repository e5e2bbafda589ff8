"""``BodyModel``: an SMPL, SMPL+H or SMPL-X body model posed from numpy arrays with smplx's
keywords."""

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
    inputs; ``landmarks`` (B, L, 3) are SMPL-X's static face landmarks (``None`` for a model
    without them); the parameters are echoed as given (``None`` where not given).
    """

    vertices: np.ndarray
    joints: np.ndarray
    landmarks: Optional[np.ndarray] = None
    betas: Optional[np.ndarray] = None
    global_orient: Optional[np.ndarray] = None
    body_pose: Optional[np.ndarray] = None
    left_hand_pose: Optional[np.ndarray] = None
    right_hand_pose: Optional[np.ndarray] = None
    jaw_pose: Optional[np.ndarray] = None
    leye_pose: Optional[np.ndarray] = None
    reye_pose: Optional[np.ndarray] = None
    expression: Optional[np.ndarray] = None
    transl: Optional[np.ndarray] = None


@dataclass
class Jacobian:
    """One body's posed vertices and the Jacobian of their coordinates.

    ``vertices`` (n, 3); ``matrix`` (3n, nb + 3K + 3): row ``3i + c`` is coordinate ``c`` of
    vertex ``i``, columns are ``[betas | global_orient, body_pose | transl]`` (``columns``
    gives the slices). For SMPL+H and SMPL-X the pose columns are the full pose's K joints in
    axis-angle (``body_pose`` then spans every joint after the root, hands as 45 values each,
    not PCA coefficients). A ``scipy.sparse.csr_matrix`` when asked for.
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


def native_params(**keywords):
    """smplx's keywords as the native calls take them: a tuple of float arrays or ``None`` in
    ``_native.KEYWORDS`` order."""
    return tuple(as_float_array(k, keywords.get(k)) for k in _native.KEYWORDS)


def _native_attribute(name, doc):
    """A read-only attribute of the native model."""
    return property(lambda self: getattr(self._native, name), doc=doc)


class BodyModel:
    """An SMPL, SMPL+H or SMPL-X body model, posed from numpy arrays.

    ``BodyModel(model="default", gender=None, skinning="lbs", dtype=np.float32,
    use_pca=True, num_pca_comps=6, flat_hand_mean=False)``

    - ``model``: ``"default"`` (the embedded CC0 SMPL model), ``"default-female"``,
      ``"default-male"``, or the path of an SMPL, SMPL+H or SMPL-X ``.pkl``/``.npz`` file
      (official, smplx or AMASS layout); ``model_type`` says which it is;
    - ``gender``: ``"neutral"``, ``"female"`` or ``"male"`` picks the built-in model's gender;
    - ``skinning``: ``"lbs"`` (linear blend skinning, as SMPL) or ``"dqbs"`` (dual quaternion);
    - ``dtype``: the output dtype when a call passes no arrays at all;
    - ``use_pca``, ``num_pca_comps``, ``flat_hand_mean``: how SMPL+H and SMPL-X hand poses are
      read, with smplx's meaning and defaults: ``num_pca_comps`` PCA coefficients per hand
      (else 45 axis-angle values), added to the model's mean hand pose unless
      ``flat_hand_mean``.

    Calling it takes smplx's keywords and shapes, batched::

        model = bodykit.BodyModel()
        out = model(betas=np.zeros((16, 10), np.float32), body_pose=np.zeros((16, 69), np.float32))
        out.vertices.shape   # (16, V, 3), float32

    Missing parameters are zeros; parameters with one row are repeated over the batch. The
    output is float64 if any input is float64, else float32. Each float input is copied once,
    into the native batch (converted to float64 on the way); the GIL is released while it runs.
    """

    def __init__(self, model: str | os.PathLike = "default", gender: str | None = None,
                 skinning: str = "lbs", dtype: type = np.float32, use_pca: bool = True,
                 num_pca_comps: int = 6, flat_hand_mean: bool = False) -> None:
        if skinning not in SKINNINGS:
            raise ParameterError(f"skinning {skinning!r}: expected 'lbs' or 'dqbs'")
        if np.dtype(dtype).type not in (np.float32, np.float64):
            raise ParameterError(f"dtype {dtype!r}: expected float32 or float64")
        self._native = _native.NativeModel(model_name(model, gender), bool(use_pca),
                                           int(num_pca_comps), bool(flat_hand_mean))
        self.skinning = skinning
        self.dtype = np.dtype(dtype).type

    def __repr__(self):
        n = self._native
        return (
            f"BodyModel({n.source!r}, {n.model_type}, gender={n.gender!r}, skinning={self.skinning!r}: "
            f"{n.num_vertices} vertices, {n.num_joints} joints, {n.num_betas} betas)"
        )

    faces = _native_attribute("faces", "Triangles, (F, 3) int64 vertex indices.")
    num_betas = _native_attribute("num_betas", "Number of shape coefficients (``betas``) the model has.")
    num_expression_coeffs = _native_attribute(
        "num_expression_coeffs", "Number of expression coefficients (SMPL-X; 0 for the others).")
    model_type = _native_attribute("model_type", '``"smpl"``, ``"smplh"`` or ``"smplx"``.')
    num_joints = _native_attribute("num_joints", "Number of joints K (24 for SMPL, 52 SMPL+H, 55 SMPL-X).")
    num_vertices = _native_attribute("num_vertices", "Number of vertices V.")
    joint_names = _native_attribute("joint_names", "One name per joint, in joint order.")
    parents = _native_attribute("parents", "Parent of each joint (-1 for the root).")
    gender = _native_attribute("gender", '``"neutral"``, ``"female"`` or ``"male"``.')
    v_template = _native_attribute("v_template", "The rest template, (V, 3) float64 metres.")

    def _arrays(self, betas, global_orient, body_pose, transl):
        """SMPL's parameters as the native calls take them ([`native_params`])."""
        return native_params(betas=betas, global_orient=global_orient, body_pose=body_pose,
                             transl=transl)

    def __call__(self, betas: ArrayLike = None, global_orient: ArrayLike = None,
                 body_pose: ArrayLike = None, left_hand_pose: ArrayLike = None,
                 right_hand_pose: ArrayLike = None, jaw_pose: ArrayLike = None,
                 leye_pose: ArrayLike = None, reye_pose: ArrayLike = None,
                 expression: ArrayLike = None, transl: ArrayLike = None,
                 return_verts: bool = True, pose2rot: bool = True, **unknown) -> ModelOutput:
        """Poses the model with smplx's keywords, each (B, ·), axis-angle radians:

        - ``betas`` (B, ≤num_betas); ``global_orient`` (B, 3); ``transl`` (B, 3) metres;
        - ``body_pose``: (B, 69) for SMPL, (B, 63) for SMPL+H and SMPL-X;
        - SMPL+H and SMPL-X: ``left_hand_pose``, ``right_hand_pose``: (B, num_pca_comps)
          with ``use_pca``, else (B, 45);
        - SMPL-X: ``jaw_pose``, ``leye_pose``, ``reye_pose`` (B, 3) and ``expression``
          (B, ≤num_expression_coeffs).

        A keyword the model type does not have raises :class:`bodykit.ParameterError` naming
        it. Returns a :class:`ModelOutput`. ``return_verts`` is accepted for smplx's sake
        (vertices are always returned); rotation matrices (``pose2rot=False``) are not taken.
        """
        if unknown:
            raise ParameterError(
                f"unknown keyword(s) {sorted(unknown)}: a body model takes "
                + ", ".join(_native.KEYWORDS)
            )
        if not pose2rot:
            raise ParameterError("pose2rot=False (rotation matrices) is not supported: pass axis-angle")
        arrays = native_params(
            betas=betas, global_orient=global_orient, body_pose=body_pose,
            left_hand_pose=left_hand_pose, right_hand_pose=right_hand_pose, jaw_pose=jaw_pose,
            leye_pose=leye_pose, reye_pose=reye_pose, expression=expression, transl=transl)
        double = result_dtype(arrays, self.dtype) is np.float64
        vertices, joints, landmarks = self._native.forward(arrays, self.skinning, double)
        return ModelOutput(vertices, joints, landmarks, *arrays)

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
        nb = 0 if betas is None else np.shape(betas)[-1]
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
