"""BodyModel's forward pass against an independent numpy LBS and the CLI, its dtypes, shapes,
broadcasting, errors, copies and GIL release."""

import threading
import tracemalloc

import numpy as np
import pytest

import bodykit
from conftest import random_params, save_params


def rodrigues(r):
    """Axis-angle (..., 3) to rotation matrices (..., 3, 3)."""
    theta = np.linalg.norm(r, axis=-1, keepdims=True)
    k = r / np.where(theta < 1e-300, 1.0, theta)
    z = np.zeros_like(k[..., 0])
    K = np.stack([z, -k[..., 2], k[..., 1], k[..., 2], z, -k[..., 0], -k[..., 1], k[..., 0], z], -1)
    K = K.reshape(k.shape[:-1] + (3, 3))
    s, c = np.sin(theta)[..., None], np.cos(theta)[..., None]
    return np.eye(3) + s * K + (1 - c) * K @ K


def reference_lbs(m, betas, global_orient, body_pose, transl):
    """SMPL's forward pass written out in numpy from the smplx-layout arrays (as smplx's lbs.py)."""
    nb = betas.shape[1]
    k = m["J_regressor"].shape[0]
    parents = [int(p) if 0 <= int(p) < k else -1 for p in m["kintree_table"][0]]
    v_shaped = m["v_template"] + np.einsum("nci,bi->bnc", m["shapedirs"][:, :, :nb], betas)
    joints = np.einsum("kn,bnc->bkc", m["J_regressor"], v_shaped)
    rot = rodrigues(np.concatenate([global_orient, body_pose], 1).reshape(-1, k, 3))
    feature = (rot[:, 1:] - np.eye(3)).reshape(len(betas), -1)
    v_posed = v_shaped + np.einsum("ncf,bf->bnc", m["posedirs"], feature)
    b = len(betas)
    g = np.zeros((b, k, 4, 4))
    g[:, :, 3, 3] = 1
    for j in range(k):
        local = np.zeros((b, 4, 4))
        local[:, :3, :3] = rot[:, j]
        local[:, :3, 3] = joints[:, j] - (joints[:, parents[j]] if parents[j] >= 0 else 0)
        local[:, 3, 3] = 1
        g[:, j] = local if parents[j] < 0 else g[:, parents[j]] @ local
    posed_joints = g[:, :, :3, 3]
    a = g.copy()
    a[:, :, :3, 3] -= np.einsum("bkij,bkj->bki", g[:, :, :3, :3], joints)
    t = np.einsum("nk,bkij->bnij", m["weights"], a)
    verts = np.einsum("bnij,bnj->bni", t[:, :, :3, :3], v_posed) + t[:, :, :3, 3]
    return verts + transl[:, None], posed_joints + transl[:, None]


def test_forward_f64_matches_numpy_reference(model, model_arrays):
    p = random_params(model, 3)
    out = model(**p)
    verts, joints = reference_lbs(model_arrays, **p)
    np.testing.assert_allclose(out.vertices, verts, rtol=0, atol=1e-10)
    np.testing.assert_allclose(out.joints, joints, rtol=0, atol=1e-10)


def test_forward_f32_matches_cli_forward(model, cli, tmp_path):
    p = {k: v.astype(np.float32) for k, v in random_params(model, 5, seed=1).items()}
    params = save_params(tmp_path / "params.npz", p)
    cli("forward", "--model", "default", "--params", params, "-o", tmp_path / "out.npz")
    expected = np.load(tmp_path / "out.npz")
    out = model(**p)
    assert out.vertices.dtype == np.float32
    # The same f32 evaluator on the same (f64-converted) numbers: the same bits.
    np.testing.assert_array_equal(out.vertices, expected["vertices"])
    np.testing.assert_array_equal(out.joints, expected["joints"])


def test_dqbs_matches_cli(cli, tmp_path):
    model = bodykit.BodyModel(skinning="dqbs")
    p = {k: v.astype(np.float32) for k, v in random_params(model, 2, seed=2).items()}
    params = save_params(tmp_path / "params.npz", p)
    cli("forward", "--model", "default", "--params", params, "--skinning", "dqbs", "-o", tmp_path / "out.npz")
    out = model(**p)
    np.testing.assert_array_equal(out.vertices, np.load(tmp_path / "out.npz")["vertices"])
    lbs = bodykit.BodyModel()(**p).vertices
    assert np.abs(lbs - model(**p).vertices).max() > 1e-4, "DQBS and LBS agree on a bent body"


def test_dtype_follows_inputs(model):
    zeros = lambda dt: np.zeros((2, 3), dt)  # noqa: E731
    assert model(transl=zeros(np.float32)).vertices.dtype == np.float32
    assert model(transl=zeros(np.float64)).vertices.dtype == np.float64
    mixed = model(transl=zeros(np.float32), betas=np.zeros((2, 10)))
    assert mixed.vertices.dtype == mixed.joints.dtype == np.float64
    assert model().vertices.dtype == np.float32
    assert bodykit.BodyModel(dtype=np.float64)().vertices.dtype == np.float64
    f32, f64 = model(transl=zeros(np.float32)), model(transl=zeros(np.float64))
    np.testing.assert_allclose(f32.vertices, f64.vertices, atol=1e-5)


def test_shapes_defaults_and_broadcasting(model):
    p = random_params(model, 4, seed=3)
    out = model(**p)
    assert out.vertices.shape == (4, model.num_vertices, 3)
    assert out.joints.shape == (4, model.num_joints, 3)
    assert model().vertices.shape == (1, model.num_vertices, 3)
    np.testing.assert_allclose(model().vertices[0], model.v_template, atol=1e-6)
    one_shape = model(betas=p["betas"][:1], body_pose=p["body_pose"])
    repeated = model(betas=np.repeat(p["betas"][:1], 4, 0), body_pose=p["body_pose"])
    np.testing.assert_array_equal(one_shape.vertices, repeated.vertices)
    # Fewer betas than the model has: the rest are zero.
    few = model(betas=p["betas"][:, :5])
    padded = model(betas=np.concatenate([p["betas"][:, :5], np.zeros((4, model.num_betas - 5))], 1))
    np.testing.assert_array_equal(few.vertices, padded.vertices)
    # Non-contiguous, read-only and list inputs give the same numbers.
    wide = np.zeros((4, 6))
    wide[:, ::2] = p["transl"]
    ro = p["transl"].copy()
    ro.flags.writeable = False
    for transl in (wide[:, ::2], ro, p["transl"].tolist()):
        np.testing.assert_array_equal(model(transl=transl).vertices, model(transl=p["transl"]).vertices)


def test_attributes(model):
    assert model.faces.shape[1] == 3 and model.faces.dtype == np.int64
    assert 0 <= model.faces.min() and model.faces.max() < model.num_vertices
    assert model.num_betas == 20
    assert len(model.joint_names) == model.num_joints == 24
    assert model.joint_names[0] == "pelvis"
    assert model.parents[0] == -1 and all(0 <= p < j for j, p in enumerate(model.parents) if j)
    assert bodykit.BodyModel(gender="female").gender == "female"
    assert "13380 vertices" in repr(model)
    assert "smplx" in (bodykit.BodyModel.__doc__ or "")


@pytest.mark.parametrize("kwargs, text", [
    (dict(body_pose=np.zeros((2, 5))), "`body_pose` has shape (5,), expected exactly (69,)"),
    (dict(betas=np.zeros((1, 300))), "`betas` has 300 coefficients but the model has 20"),
    (dict(transl=np.zeros((2, 3)), betas=np.zeros((3, 10))), "`transl` has 2 rows but the batch has 3 bodies"),
    (dict(transl=np.zeros((2, 3, 1))), "`transl` must have shape (B, 3)"),
    (dict(transl=np.array([["a", "b", "c"]])), "`transl` must be numeric"),
    (dict(foot_pose=np.zeros((1, 3))), "unknown keyword(s) ['foot_pose']"),
])
def test_bad_arguments_raise_parameter_error(model, kwargs, text):
    with pytest.raises(bodykit.ParameterError) as e:
        model(**kwargs)
    assert text in str(e.value)
    assert isinstance(e.value, bodykit.Error)


def test_bad_model_raises_model_error(tmp_path):
    with pytest.raises(bodykit.ModelError, match="unknown model `no-such-model`"):
        bodykit.BodyModel("no-such-model")
    bad = tmp_path / "broken.npz"
    bad.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(bodykit.ModelError, match="broken.npz"):
        bodykit.BodyModel(bad)
    with pytest.raises(bodykit.ParameterError, match="skinning"):
        bodykit.BodyModel(skinning="linear")
    with pytest.raises(bodykit.ParameterError, match="built-in"):
        bodykit.BodyModel(bad, gender="male")


def test_python_layer_copies_no_float_input(model):
    # float32/float64 inputs reach the native call as they are: the Python side allocates
    # nothing of their size (the native side converts each at most once; its own
    # allocations and the outputs it hands over are not numpy's, so tracemalloc sees them not).
    p = {k: np.ascontiguousarray(v.astype(np.float32)) for k, v in random_params(model, 2048).items()}
    smallest = min(a.nbytes for a in p.values())
    model(**p)
    tracemalloc.start()
    try:
        model(**p)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < smallest / 2, (peak, smallest)
    # ... and a converted input is converted once: an int array becomes float64 a single time.
    ints = np.zeros((2048, 3), np.int64)
    tracemalloc.start()
    try:
        model(transl=ints)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert 2048 * 3 * 8 <= peak < 2 * 2048 * 3 * 8, peak


def test_gil_is_released_during_forward(model):
    # A Python thread keeps counting while a long forward pass runs in another one; with
    # the GIL held it could not run at all until the call returned.
    p = random_params(model, 512, seed=4)
    model(**p)
    running, counts, started = threading.Event(), [], threading.Event()

    def work():
        started.set()
        running.set()
        for _ in range(3):
            model(**p)
        running.clear()

    seen = 0
    t = threading.Thread(target=work)
    t.start()
    started.wait()
    while t.is_alive():
        if running.is_set():
            seen += 1
    t.join()
    counts.append(seen)
    assert seen > 1000, counts


def test_jacobian_matches_central_differences(model):
    p = {k: v[0] for k, v in random_params(model, 1, seed=5).items()}
    sel = [0, 17, 4000, model.num_vertices - 1]
    jac = model.jacobian(**p, vertices=sel)
    np.testing.assert_allclose(jac.vertices, model(**p).vertices[0, sel], atol=1e-12)
    nb = model.num_betas
    assert jac.matrix.shape == (3 * len(sel), nb + 3 * model.num_joints + 3)
    h = 1e-6
    for name, cols in jac.columns.items():
        for i in range(cols.stop - cols.start):
            plus = {k: v.copy() for k, v in p.items()}
            minus = {k: v.copy() for k, v in p.items()}
            plus[name][i] += h
            minus[name][i] -= h
            d = (model(**plus).vertices[0, sel] - model(**minus).vertices[0, sel]) / (2 * h)
            np.testing.assert_allclose(jac.matrix[:, cols.start + i], d.ravel(), atol=1e-6,
                                       err_msg=f"{name}[{i}]")
    sparse = model.jacobian(**p, sparse=True)
    assert sparse.matrix.shape == (3 * model.num_vertices, jac.matrix.shape[1])
    np.testing.assert_array_equal(sparse.matrix[[3 * 17 + c for c in range(3)]].toarray(), jac.matrix[3:6])


def test_export_matches_cli(model, cli, tmp_path):
    p = random_params(model, 3, seed=6)
    p["betas"] = np.repeat(p["betas"][:1], 3, 0)  # an animated glTF holds one subject
    params = save_params(tmp_path / "params.npz", p)
    for ext in ("obj", "ply", "glb"):
        cli("export", "--model", "default", "--params", params, "-o", tmp_path / f"cli.{ext}")
        model.export(tmp_path / f"py.{ext}", **p)
        assert (tmp_path / f"py.{ext}").read_bytes() == (tmp_path / f"cli.{ext}").read_bytes(), ext
    with pytest.raises(bodykit.ModelError, match="out.xyz"):
        model.export(tmp_path / "out.xyz", **p)


def test_measure_matches_cli(model, cli, tmp_path):
    import json

    p = random_params(model, 1, seed=7, scale=0.1)
    params = save_params(tmp_path / "params.npz", p)
    for flags, rest in (([], False), (["--rest-pose"], True)):
        expected = json.loads(cli("measure", "--params", params, *flags))["measurements"]
        assert bodykit.measure(rest_pose=rest, **p) == expected
