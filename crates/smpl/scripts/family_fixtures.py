"""Synthetic SMPL+H and SMPL-X models in each official layout, and smplx's outputs on them.

    python3 crates/smpl/scripts/family_fixtures.py

Creates .venv beside itself (numpy, scipy, torch, smplx) on first run; BODYKIT_FIXTURE_VENV=0
uses the current interpreter instead. The meshes are testdata/smpl/make_fixtures.py's tubes
(3 vertices a ring here: 138 vertices). Writes testdata/smpl/family/:
  smplh.pkl         MANO's SMPLH_{female,male}.pkl layout, Python 2 chumpy pickle: SMPL's keys plus
                    hands_components{l,r} (45, 45), hands_mean{l,r} (45,), hands_coeffs{l,r}; 16 betas
  smplh_amass.npz   AMASS's smplh/{gender}/model.npz: dense J_regressor, no hand arrays
  smplx_v1.npz      SMPL-X v1.0: shapedirs (N, 3, 20) = 10 shape + 10 expression, hands, landmarks, vt/ft
  smplx_v1.pkl      the same as a Python 2 pickle
  smplx_2020.npz    SMPL-X 2020: shapedirs (N, 3, 400) = 300 shape + 100 expression
  NAME_ref.npz      for each model file, cases of smplx keyword combinations, 2 bodies each: case i
                    holds `{i}_options` = [use_pca, num_pca_comps, flat_hand_mean, num_betas,
                    num_expression_coeffs], the keyword inputs `{i}_{keyword}` and smplx's f64 outputs
                    `{i}_vertices`, `{i}_joints` (the model's own joints) and, for SMPL-X, `{i}_landmarks`.
"""
import os, subprocess, sys

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv")
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
if sys.prefix != VENV and os.environ.get("BODYKIT_FIXTURE_VENV") != "0":
    py = os.path.join(VENV, "bin", "python")
    if not os.path.exists(py):
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
        subprocess.check_call([py, "-m", "pip", "install", "-q", "numpy", "scipy", "torch", "smplx"])
    os.execv(py, [py, __file__] + sys.argv[1:])

import pickle, runpy

import numpy as np

os.environ["BODYKIT_FIXTURE_VENV"] = "0"  # already in the right interpreter
sys.path.insert(0, os.path.join(ROOT, "testdata", "smpl"))
import make_fixtures as mf  # noqa: E402  (the tube meshes and the chumpy stub)

OUT = os.path.join(ROOT, "testdata", "smpl", "family")
BODIES = 2


def small(m):
    """posedirs in float32, as the files stay small (both layouts and smplx see the same values)."""
    m["posedirs"] = m["posedirs"].astype(np.float32)
    return m


def with_hands(m, rng):
    """Adds both hands' PCA spaces: orthonormal components, a non-flat mean, coefficients."""
    for side in "lr":
        q, _ = np.linalg.qr(rng.standard_normal((45, 45)))
        m["hands_components" + side] = q.T.copy()
        m["hands_mean" + side] = 0.15 * rng.standard_normal(45)
        m["hands_coeffs" + side] = rng.standard_normal((5, 45))
    return m


def smplx_model(rng, columns):
    """A 55-joint SMPL-X-layout dict with `columns` shapedirs columns (20 or 400)."""
    m = with_hands(small(mf.make_model(seed=2, num_betas=columns, extra_joints=30, face_joints=True, sides=3)), rng)
    sd = np.asarray(m["shapedirs"]).copy()
    if columns == 400:  # only the first 16 shape and 16 expression columns are nonzero: small files
        sd[:, :, 16:300] = 0.0
        sd[:, :, 316:] = 0.0
    m["shapedirs"] = sd
    nf = len(m["f"])
    m["lmk_faces_idx"] = rng.integers(0, nf, 8).astype(np.int64)
    b = rng.uniform(0.1, 1.0, (8, 3))
    m["lmk_bary_coords"] = b / b.sum(1, keepdims=True)
    m["dynamic_lmk_faces_idx"] = rng.integers(0, nf, (4, 3)).astype(np.int64)
    b = rng.uniform(0.1, 1.0, (4, 3, 3))
    m["dynamic_lmk_bary_coords"] = b / b.sum(2, keepdims=True)
    m["vt"] = rng.uniform(0, 1, (len(m["v_template"]), 2))
    m["ft"] = m["f"].astype(np.int64)
    return m


def npz_layout(m, hands=True):
    """The npz content: plain arrays (make_fixtures.plain) plus the family's arrays."""
    data = mf.plain(m)
    extra = ["lmk_faces_idx", "lmk_bary_coords", "dynamic_lmk_faces_idx", "dynamic_lmk_bary_coords", "vt", "ft"]
    if hands:
        extra += [k + s for k in ["hands_components", "hands_mean", "hands_coeffs"] for s in "lr"]
    data.update({k: m[k] for k in extra if k in m})
    return data


def write_py2_pickle(m, path):
    tmp = path + ".py3"
    with open(tmp, "wb") as fh:  # fast: no memo, which py2_pickle.py rewrites only below 256 entries
        pickler = pickle.Pickler(fh, protocol=2)
        pickler.fast = True
        pickler.dump({k: v for k, v in m.items() if k != "joint_names"})
    argv, sys.argv = sys.argv, ["py2_pickle.py", tmp, path]
    runpy.run_path(os.path.join(mf.SHARED_TOOLS, "py2_pickle.py"), run_name="__main__")
    sys.argv = argv
    os.remove(tmp)


def smplx_outputs(kind, data, options, inputs):
    """smplx (torch, f64) on `data` with constructor `options`, called with keyword `inputs`.
    smplx.SMPLX reads only files, with SMPL-X's vertex ids: it gets `data` as an npz, and the
    extra vertex joints (not compared) all at vertex 0, as for SMPL+H."""
    import tempfile
    import torch, smplx
    from smplx.utils import Struct

    data = dict(data)
    if "hands_componentsl" not in data:  # smplx's SMPLH always reads them; unused with these options
        for side in "lr":
            data["hands_components" + side] = np.zeros((45, 45))
            data["hands_mean" + side] = np.zeros(45)
    ids = {key: 0 for key in ["nose", "reye", "leye", "rear", "lear", "LBigToe", "LSmallToe", "LHeel",
                              "RBigToe", "RSmallToe", "RHeel"] + [h + t for h in "lr" for t in
                                                                   ["thumb", "index", "middle", "ring", "pinky"]]}
    use_pca, ncomps, flat, nb, ne = options
    kw = dict(dtype=torch.float64, batch_size=BODIES, use_pca=bool(use_pca), num_pca_comps=int(ncomps),
              flat_hand_mean=bool(flat), num_betas=int(nb))
    if kind == "smplx":
        smplx.body_models.VERTEX_IDS["smplx"] = ids
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "model.npz")
            np.savez(path, **data)
            model = smplx.SMPLX(model_path=path, ext="npz", num_expression_coeffs=int(ne),
                                use_face_contour=False, **kw)
    else:
        model = smplx.SMPLH(model_path="", data_struct=Struct(**data), vertex_ids=ids, **kw)
    t = lambda x: torch.tensor(x, dtype=torch.float64)
    with torch.no_grad():
        out = model(**{k: t(v) for k, v in inputs.items()})
    k = len(data["kintree_table"][0])
    res = {"vertices": out.vertices.numpy(), "joints": out.joints[:, :k].numpy()}
    if kind == "smplx":
        res["landmarks"] = out.joints[:, -len(data["lmk_faces_idx"]):].numpy()  # after the vertex joints
    return res


def reference(kind, data, cases, path, rng):
    """Runs each case (options) on random keyword inputs and writes the reference npz."""
    out = {}
    for i, options in enumerate(cases):
        use_pca, ncomps, flat, nb, ne = options
        hand = ncomps if use_pca else 45
        inputs = {
            "betas": rng.uniform(-1.5, 1.5, (BODIES, nb)),
            "global_orient": 0.3 * rng.standard_normal((BODIES, 3)),
            "body_pose": 0.3 * rng.standard_normal((BODIES, 63)),
            "left_hand_pose": 0.5 * rng.standard_normal((BODIES, hand)),
            "right_hand_pose": 0.5 * rng.standard_normal((BODIES, hand)),
            "transl": rng.uniform(-1, 1, (BODIES, 3)),
        }
        if kind == "smplx":
            inputs.update({
                "jaw_pose": 0.3 * rng.standard_normal((BODIES, 3)),
                "leye_pose": 0.3 * rng.standard_normal((BODIES, 3)),
                "reye_pose": 0.3 * rng.standard_normal((BODIES, 3)),
                "expression": rng.uniform(-1.5, 1.5, (BODIES, ne)),
            })
        res = smplx_outputs(kind, data, options, inputs)
        out[f"{i}_options"] = np.array(options, dtype=np.int64)
        out.update({f"{i}_{k}": v for k, v in {**inputs, **res}.items()})
    np.savez_compressed(path, **out)


def main():
    import torch

    torch.set_num_threads(1)
    os.makedirs(OUT, exist_ok=True)
    rng = np.random.default_rng(19)
    # (use_pca, num_pca_comps, flat_hand_mean, num_betas, num_expression_coeffs)
    smplh = with_hands(small(mf.make_model(seed=1, num_betas=16, extra_joints=30, sides=3)), rng)
    write_py2_pickle(smplh, os.path.join(OUT, "smplh.pkl"))
    reference("smplh", npz_layout(smplh), [(1, 6, 0, 10, 0), (0, 45, 1, 10, 0), (1, 12, 1, 10, 0),
                                            (0, 45, 0, 10, 0)], os.path.join(OUT, "smplh_ref.npz"), rng)
    amass = npz_layout(smplh, hands=False)
    np.savez_compressed(os.path.join(OUT, "smplh_amass.npz"), **amass)
    reference("smplh", amass, [(0, 45, 1, 10, 0)], os.path.join(OUT, "smplh_amass_ref.npz"), rng)

    v1 = smplx_model(rng, 20)
    np.savez_compressed(os.path.join(OUT, "smplx_v1.npz"), **npz_layout(v1))
    write_py2_pickle(v1, os.path.join(OUT, "smplx_v1.pkl"))
    reference("smplx", npz_layout(v1), [(1, 6, 0, 10, 10), (0, 45, 1, 10, 10), (1, 12, 0, 8, 10),
                                         (0, 45, 0, 10, 10)], os.path.join(OUT, "smplx_v1_ref.npz"), rng)
    x2020 = smplx_model(rng, 400)
    np.savez_compressed(os.path.join(OUT, "smplx_2020.npz"), **npz_layout(x2020))
    reference("smplx", npz_layout(x2020), [(1, 6, 0, 16, 16), (0, 45, 0, 16, 12)],
              os.path.join(OUT, "smplx_2020_ref.npz"), rng)
    print("fixtures written to", OUT)


if __name__ == "__main__":
    main()
