"""Type stubs of bodykit's native module (the Rust half; use the Python API in `bodykit`)."""

import os
from typing import Any, Callable, Optional, Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.floating[Any]]
Path = str | os.PathLike[str]
# smplx's keywords in KEYWORDS order (betas, global_orient, body_pose, left_hand_pose,
# right_hand_pose, jaw_pose, leye_pose, reye_pose, expression, transl), each optional.
Params = tuple[Optional[FloatArray], ...]

KEYWORDS: list[str]

class Error(Exception): ...
class ParameterError(Error): ...
class ModelError(Error): ...
class C3dError(Error): ...
class MoshError(Error): ...
class FitError(Error): ...

class NativeModel:
    def __init__(self, model: str, use_pca: bool, num_pca_comps: int, flat_hand_mean: bool) -> None: ...
    num_betas: int
    num_expression_coeffs: int
    model_type: str
    num_vertices: int
    num_joints: int
    joint_names: list[str]
    parents: list[int]
    gender: str
    source: str
    faces: npt.NDArray[np.int64]
    v_template: npt.NDArray[np.float64]
    shapedirs: npt.NDArray[np.float64]
    j_regressor: npt.NDArray[np.float64]
    def forward(
        self,
        params: Params,
        skinning: str,
        double: bool,
    ) -> tuple[FloatArray, FloatArray, Optional[FloatArray]]: ...
    def jacobian(
        self,
        params: Params,
        vertices: Optional[Sequence[int]],
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def vjp(
        self,
        params: Params,
        grad_vertices: FloatArray,
    ) -> list[npt.NDArray[np.float64]]: ...
    def export(
        self,
        path: str,
        params: Params,
        fps: Optional[float],
        frame: Optional[int],
        pose_correctives: bool,
        up: str,
    ) -> None: ...
    def measure(
        self,
        params: Params,
        rest_pose: bool,
    ) -> str: ...

def read_c3d(path: Path) -> dict[str, Any]: ...
def mosh(
    npz: Path,
    report: Optional[Path],
    c3d: Optional[Path] = None,
    markers: Optional[FloatArray] = None,
    labels: Optional[Sequence[str]] = None,
    rate: Optional[float] = None,
    markerset: Optional[str] = None,
    model: str = "default",
    gender: str = "auto",
    holdout: Sequence[str] = (),
    soft_tissue: bool = False,
    frames: Optional[str] = None,
    shape_frames: Optional[int] = None,
    progress: Optional[Callable[[str], None]] = None,
) -> str: ...
def fit_rgbd(
    color: Sequence[Path],
    depth: Sequence[Path],
    background_depth: Path,
    camera: Path,
    model: str = "default",
    progress: Optional[Callable[[str, int, int], None]] = None,
) -> dict[str, Any]: ...
