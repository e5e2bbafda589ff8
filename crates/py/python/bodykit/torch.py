"""bodykit as a ``torch.nn.Module``: the forward pass is bodykit's, and the vertices' backward
is its analytic LBS Jacobian (a vector-Jacobian product in float64, with the GIL released).

Importing this module imports torch (bodykit itself does not depend on it). Tensors are
evaluated on the CPU; gradients flow to ``betas``, ``global_orient``, ``body_pose`` and
``transl``. The joints are posed by the same kinematic chain written in torch (K joints, so
cheap), which gives them autograd gradients of their own.
"""

import numpy as np
import torch

from bodykit.body_model import BodyModel as _NumpyModel
from bodykit.body_model import ModelOutput, native_params

__all__ = ["BodyModel"]


def _numpy(t):
    return None if t is None else t.detach().cpu().numpy()


class _Vertices(torch.autograd.Function):
    """Posed vertices of (betas, global_orient, body_pose, transl); backward by bodykit's Jacobian."""

    @staticmethod
    def forward(ctx, native, skinning, betas, global_orient, body_pose, transl):
        arrays = native_params(betas=_numpy(betas), global_orient=_numpy(global_orient),
                               body_pose=_numpy(body_pose), transl=_numpy(transl))
        vertices, _, _ = native.forward(arrays, skinning, betas.dtype == torch.float64)
        ctx.native = native
        ctx.save_for_backward(betas, global_orient, body_pose, transl)
        return torch.from_numpy(vertices)

    @staticmethod
    def backward(ctx, grad):
        betas, global_orient, body_pose, transl = ctx.saved_tensors
        arrays = native_params(betas=_numpy(betas).astype(np.float64),
                               global_orient=_numpy(global_orient).astype(np.float64),
                               body_pose=_numpy(body_pose).astype(np.float64),
                               transl=_numpy(transl).astype(np.float64))
        g = np.ascontiguousarray(_numpy(grad), dtype=np.float64)
        gb, gp, gt = ctx.native.vjp(arrays, g)
        as_t = lambda a, like: torch.from_numpy(a).to(like.dtype)  # noqa: E731
        return (None, None, as_t(gb, betas), as_t(gp[:, :3], global_orient),
                as_t(gp[:, 3:], body_pose), as_t(gt, transl))


def _rodrigues(r):
    """Axis-angle (..., 3) to rotation matrices (..., 3, 3), differentiable at 0."""
    angle = torch.sqrt((r * r).sum(-1, keepdim=True) + torch.finfo(r.dtype).tiny)
    axis = r / angle
    x, y, z = axis.unbind(-1)
    zero = torch.zeros_like(x)
    k = torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], -1).reshape(r.shape[:-1] + (3, 3))
    s, c = torch.sin(angle)[..., None], torch.cos(angle)[..., None]
    return torch.eye(3, dtype=r.dtype) + s * k + (1 - c) * (k @ k)


class BodyModel(torch.nn.Module):
    """``bodykit.BodyModel`` as a torch module: same arguments, tensors in and out.

    ``forward(betas=None, global_orient=None, body_pose=None, transl=None)`` takes
    (B, ·) float32/float64 tensors (missing ones are zeros of the batch's dtype; single rows
    broadcast) and returns a :class:`bodykit.ModelOutput` of tensors. Skinning is LBS (the
    Jacobian's). ``torch.autograd.gradcheck`` passes in float64.
    """

    def __init__(self, model="default", gender=None, dtype=torch.float32):
        super().__init__()
        self.body = _NumpyModel(model, gender=gender)
        self.dtype = dtype
        native = self.body._native
        j = native.j_regressor
        self.register_buffer("joint_template", torch.from_numpy(j @ native.v_template))
        self.register_buffer("joint_dirs", torch.from_numpy(np.einsum("kn,ncb->kcb", j, native.shapedirs)))
        self.parents = native.parents

    @property
    def faces(self):
        """Triangles, (F, 3) int64 (``.body`` has the other attributes of :class:`bodykit.BodyModel`)."""
        return self.body.faces

    def _joints(self, betas, rot, transl):
        """Posed joints (B, K, 3) by the kinematic chain, in torch."""
        dtype = betas.dtype
        nb = betas.shape[1]
        rest = self.joint_template.to(dtype) + torch.einsum("kcb,nb->nkc", self.joint_dirs[:, :, :nb].to(dtype), betas)
        world_r, world_t = [], []
        for k, p in enumerate(self.parents):
            if p < 0:
                world_r.append(rot[:, k])
                world_t.append(rest[:, k])
            else:
                world_t.append(world_t[p] + (world_r[p] @ (rest[:, k] - rest[:, p])[..., None])[..., 0])
                world_r.append(world_r[p] @ rot[:, k])
        return torch.stack(world_t, 1) + transl[:, None]

    def forward(self, betas=None, global_orient=None, body_pose=None, transl=None, **kwargs):
        given = [t for t in (betas, global_orient, body_pose, transl) if t is not None]
        dtype = given[0].dtype if given else self.dtype
        b = max([t.shape[0] for t in given] or [1])
        k = self.body.num_joints
        full = lambda t, width: (torch.zeros(b, width, dtype=dtype) if t is None  # noqa: E731
                                 else t.to(dtype).expand(b, width))
        betas = full(betas, betas.shape[-1] if betas is not None else self.body.num_betas)
        global_orient, body_pose, transl = full(global_orient, 3), full(body_pose, 3 * (k - 1)), full(transl, 3)
        if kwargs:
            self.body(**kwargs)  # raises bodykit.ParameterError naming them
        vertices = _Vertices.apply(self.body._native, "lbs", betas.contiguous(), global_orient.contiguous(),
                                   body_pose.contiguous(), transl.contiguous())
        rot = _rodrigues(torch.cat([global_orient, body_pose], 1).reshape(b, k, 3))
        joints = self._joints(betas, rot, transl)
        return ModelOutput(vertices, joints, betas=betas, global_orient=global_orient,
                           body_pose=body_pose, transl=transl)
