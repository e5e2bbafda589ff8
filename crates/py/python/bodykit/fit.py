"""Body measurements and RGB-D fits: thin wrappers over bodykit's library calls."""

import os

from bodykit import _native
from bodykit._progress import Reporter
from bodykit.body_model import BodyModel


def measure(model="default", betas=None, global_orient=None, body_pose=None, transl=None,
            rest_pose=False):
    """Height, chest, waist and hip girths, inseam and arm length (cm) of one body, as
    ``bodykit measure`` gives them; ``model`` is a name, a path or a :class:`BodyModel`."""
    if not isinstance(model, BodyModel):
        model = BodyModel(model)
    return model.measure(betas, global_orient, body_pose, transl, rest_pose=rest_pose)


def fit_rgbd(color, depth, background_depth, camera, model="default", progress=True):
    """Fits body shape, pose, albedo, SH light and the colour–depth offset to colour + depth
    images (thesis Sec 4.6.1), as ``bodykit fit rgbd`` does.

    ``color``/``depth``: one colour PNG and one 16-bit millimetre depth PNG per view;
    ``background_depth``: the scene without the person; ``camera``: ``CAM.json``.
    ``progress``: ``True`` (tqdm bar, or stderr lines), ``False``, or a callable
    ``(stage, iteration, max_iterations)``. Ctrl-C stops the fit and raises KeyboardInterrupt.

    Returns a dict: ``betas``, ``poses`` (views, 3K), ``trans`` (views, 3), ``albedo`` (N, 3),
    ``sh`` (9), ``color_offset`` (3) and ``stages`` ((name, seconds, iterations, initial cost,
    final cost) per stage).
    """
    paths = lambda ps: [os.fspath(p) for p in ps]  # noqa: E731
    with Reporter(progress, "fit") as shown:
        return _native.fit_rgbd(paths(color), paths(depth), os.fspath(background_depth),
                                os.fspath(camera), model=os.fspath(model), progress=shown.tick)
