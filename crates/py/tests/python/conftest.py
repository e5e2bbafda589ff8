"""Shared fixtures: the `bodykit` binary of the same build (BODYKIT_CLI), the test data folder,
the default model, and the model's arrays in smplx's npz layout (from `bodykit model convert`)."""

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import bodykit


@pytest.fixture(scope="session")
def cli():
    """Runs the `bodykit` binary with the given arguments and returns its stdout."""
    path = os.environ.get("BODYKIT_CLI", "")
    if not os.path.isfile(path):
        pytest.fail(f"no bodykit binary at BODYKIT_CLI={path!r}: `cargo build -p bodykit-cli` makes it")

    def run(*args):
        out = subprocess.run([path, *map(str, args)], capture_output=True, text=True)
        assert out.returncode == 0, f"bodykit {' '.join(map(str, args))} failed:\n{out.stderr}"
        return out.stdout

    return run


@pytest.fixture(scope="session")
def testdata():
    path = Path(os.environ.get("BODYKIT_TESTDATA", Path(__file__).parents[4] / "testdata"))
    assert path.is_dir(), f"no test data at {path}"
    return path


@pytest.fixture(scope="session")
def model():
    return bodykit.BodyModel("default")


@pytest.fixture(scope="session")
def model_arrays(cli, tmp_path_factory):
    """The default model as `bodykit model convert default -o X.npz` writes it (smplx layout)."""
    path = tmp_path_factory.mktemp("model") / "default.npz"
    cli("model", "convert", "default", "-o", path)
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def random_params(model, b, seed=0, scale=0.3):
    """B bodies' smplx-style parameters in float64."""
    rng = np.random.default_rng(seed)
    return dict(
        betas=rng.normal(size=(b, model.num_betas)),
        global_orient=rng.normal(scale=scale, size=(b, 3)),
        body_pose=rng.normal(scale=scale, size=(b, 3 * (model.num_joints - 1))),
        transl=rng.normal(scale=0.5, size=(b, 3)),
    )


def save_params(path, p):
    """The parameters as the CLI reads them: betas, poses (B, 3K), trans."""
    np.savez(path, betas=p["betas"], poses=np.concatenate([p["global_orient"], p["body_pose"]], 1),
             trans=p["transl"])
    return path
