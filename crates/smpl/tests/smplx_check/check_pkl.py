"""Checks `bodykit model convert ... -o X.pkl` against the real smplx, numpy and scipy.

For each case it converts a model to a .pkl with the given bodykit binary, loads the file with
plain `pickle.load` (default encoding and encoding='latin1', warnings recorded), builds
`smplx.create(...)` (a file named `SMPL_*.pkl`, or a folder holding `smpl/SMPL_NEUTRAL.pkl` with
model_type='smpl': smplx takes the model type from the file name), poses fixed bodies with it
and compares the vertices and the 24 joints against `bodykit forward` on the source model, and for
the real-chumpy fixture also against the published formula's outputs evaluated by chumpy.

usage: check_pkl.py BODYKIT WORKDIR FIXTURES   (FIXTURES: testdata/smpl/chumpy)
Prints one line per check and a closing 'N passed, N failed'; exits non-zero on a failure.
"""

import os
import pickle
import subprocess
import sys
import warnings

import numpy as np
import scipy
import scipy.sparse
import smplx
import torch

TOL = 1e-6  # metres
BODIES = 4


def convert(bodykit, source, out, extra):
    subprocess.run([bodykit, "model", "convert", source, "-o", out, *extra], check=True)


def load_checks(path):
    """The file loads with plain pickle under both encodings into the same arrays; returns the
    dict and the warnings numpy/scipy raised while loading."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with open(path, "rb") as f:
            latin1 = pickle.load(f, encoding="latin1")
        with open(path, "rb") as f:
            plain = pickle.load(f)
    assert latin1.keys() == plain.keys()
    for key, value in latin1.items():
        other = plain[key]
        if scipy.sparse.issparse(value):
            assert (value != other).nnz == 0, key
        elif isinstance(value, np.ndarray):
            assert np.array_equal(value, other), key
        else:
            assert value == other, key
    for key in ["v_template", "shapedirs", "posedirs", "weights", "J", "kintree_table", "f"]:
        assert isinstance(latin1[key], np.ndarray), key
    assert isinstance(latin1["J_regressor"], scipy.sparse.csc_matrix)
    messages = sorted({f"{w.category.__name__}: {w.message}" for w in caught})
    return latin1, messages


def random_bodies(num_betas, seed):
    rng = np.random.default_rng(seed)
    betas = rng.uniform(-2.0, 2.0, (BODIES, num_betas))
    poses = rng.normal(0.0, 0.4, (BODIES, 72))
    trans = rng.uniform(-1.0, 1.0, (BODIES, 3))
    return betas, poses, trans


def smplx_forward(path, num_betas, num_vertices, betas, poses, trans):
    """`path`: an `SMPL_*.pkl` file or a folder of `smpl/SMPL_NEUTRAL.pkl`."""
    kwargs = {}
    if num_vertices != 6890:
        # smplx picks extra keypoints (nose, toes, finger tips) by SMPL-topology vertex ids.
        kwargs["vertex_ids"] = {k: 0 for k in smplx.vertex_ids.vertex_ids["smplh"]}
    model = smplx.create(path, model_type="smpl", num_betas=num_betas, dtype=torch.float64, **kwargs)

    def t(a):
        return torch.tensor(a, dtype=torch.float64)

    with torch.no_grad():
        out = model(betas=t(betas), global_orient=t(poses[:, :3]), body_pose=t(poses[:, 3:]), transl=t(trans))
    return model, out.vertices.numpy(), out.joints.numpy()[:, :24]


def bodykit_forward(bodykit, workdir, name, source, betas, poses, trans):
    params = os.path.join(workdir, f"{name}_params.npz")
    output = os.path.join(workdir, f"{name}_posed.npz")
    np.savez(params, betas=betas, poses=poses, trans=trans)
    subprocess.run([bodykit, "forward", "--model", source, "--params", params, "-o", output], check=True)
    posed = np.load(output)
    return posed["vertices"].astype(np.float64), posed["joints"].astype(np.float64)


def max_dist(a, b):
    return float(np.linalg.norm(a - b, axis=-1).max())


def main():
    bodykit, workdir, fixtures = sys.argv[1:4]
    os.makedirs(workdir, exist_ok=True)
    chumpy_model = os.path.join(fixtures, "smpl_tiny_py3.pkl")
    print(f"numpy {np.__version__}, scipy {scipy.__version__}, torch {torch.__version__}, smplx {smplx.__file__}")
    folder = os.path.join(workdir, "models")
    os.makedirs(os.path.join(folder, "smpl"), exist_ok=True)
    # (name, source model, convert flags, num_betas asked of smplx, num_betas smplx must use,
    #  the pkl written, what smplx.create is given)
    cases = [
        ("default", "default", [], 20, 10, "SMPL_default.pkl", None),
        ("default_b10", "default", ["--betas", "10"], 10, 10, "SMPL_default_b10.pkl", None),
        ("chumpy", chumpy_model, [], 10, 10, "models/smpl/SMPL_NEUTRAL.pkl", folder),
    ]
    passed = failed = 0

    def check(label, ok, detail):
        nonlocal passed, failed
        passed += ok
        failed += not ok
        print(f"{'ok  ' if ok else 'FAIL'} {label}: {detail}")

    for seed, (name, source, flags, asked, used, file_name, create_arg) in enumerate(cases):
        path = os.path.join(workdir, file_name)
        convert(bodykit, source, path, flags)
        data, messages = load_checks(path)
        numpy_warnings = [m for m in messages if "numpy" in m]
        check(f"{name}: pickle.load", not numpy_warnings,
              f"{os.path.getsize(path)} bytes, shapedirs {data['shapedirs'].shape}, warnings {messages or 'none'}")
        file_betas = data["shapedirs"].shape[-1]
        betas, poses, trans = random_bodies(used, seed)
        model, verts, joints = smplx_forward(create_arg or path, asked, data["v_template"].shape[0], betas, poses, trans)
        check(f"{name}: smplx num_betas", model.num_betas == used,
              f"asked {asked} of a {file_betas}-beta file, smplx uses {model.num_betas}")
        padded = np.concatenate([betas, np.zeros((BODIES, file_betas - used))], axis=1)
        ref_verts, ref_joints = bodykit_forward(bodykit, workdir, name, source, padded, poses, trans)
        dv, dj = max_dist(verts, ref_verts), max_dist(joints, ref_joints)
        check(f"{name}: smplx vs bodykit forward", max(dv, dj) < TOL,
              f"max vertex error {dv:.3g} m, joint error {dj:.3g} m")

    expected = np.load(os.path.join(fixtures, "smpl_tiny_expected.npz"))
    _, verts, joints = smplx_forward(folder, 10, 600,
                                     expected["betas"], expected["poses"], expected["trans"])
    dv = max_dist(verts, expected["vertices"])
    dj = max_dist(joints, expected["joints"])
    check("chumpy: smplx vs chumpy's published formula", max(dv, dj) < TOL,
          f"{len(expected['betas'])} bodies, max vertex error {dv:.3g} m, joint error {dj:.3g} m")
    print(f"{passed} passed, {failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
