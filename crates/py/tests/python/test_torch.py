"""bodykit.torch: its outputs equal BodyModel's, and autograd's gradcheck passes (skipped where
torch is not installed; bench/peers/bodykit_python.py also compares the gradients with smplx's)."""

import sys

import numpy as np
import pytest

from conftest import random_params

torch = pytest.importorskip("torch")
import bodykit  # noqa: E402
import bodykit.torch  # noqa: E402


@pytest.fixture(scope="module")
def torch_model():
    return bodykit.torch.BodyModel()


def test_import_bodykit_does_not_import_torch():
    import subprocess

    code = "import sys, bodykit; bodykit.BodyModel(); print('torch' in sys.modules)"
    assert subprocess.check_output([sys.executable, "-c", code], text=True).strip() == "False"


def test_outputs_equal_body_model(model, torch_model):
    p = random_params(model, 3, seed=8)
    ours = torch_model(**{k: torch.tensor(v) for k, v in p.items()})
    expected = model(**p)
    np.testing.assert_array_equal(ours.vertices.numpy(), expected.vertices)
    np.testing.assert_allclose(ours.joints.numpy(), expected.joints, atol=1e-12)
    f32 = torch_model(**{k: torch.tensor(v, dtype=torch.float32) for k, v in p.items()})
    assert f32.vertices.dtype == f32.joints.dtype == torch.float32


def test_gradcheck(model, torch_model):
    p = random_params(model, 2, seed=9)
    inputs = tuple(torch.tensor(v, requires_grad=True) for v in p.values())
    assert torch.autograd.gradcheck(lambda *a: torch_model(*a).vertices, inputs, fast_mode=True,
                                    atol=1e-6, rtol=1e-5)
    assert torch.autograd.gradcheck(lambda *a: torch_model(*a).joints, inputs, atol=1e-6, rtol=1e-5)
