"""Check that smplx loads the embedded default models and poses them as bodykit does.

    python3 crates/train/scripts/check_smplx.py [--bodykit PATH] [--write-fixture]

Creates .venv beside itself (numpy, torch, smplx) on first run (BODYKIT_SMPLX_VENV=0: use the
current interpreter). For each of default, default-female and default-male it
  1. runs `bodykit model convert NAME -o NAME.npz` and loads the file with
     smplx.SMPL(model_path, data_struct=Struct(**np.load(NAME.npz))) in f64 (shapedirs zero-padded
     to smplx's 300 columns in memory, else smplx keeps only 10 of the 20 betas),
  2. poses it at fixed random betas / poses / translations (body 0: zero pose),
  3. runs `bodykit forward` (batched f32) on the same inputs and prints the max difference.
With --write-fixture it also writes testdata/train/smplx_default.npz (the inputs, the
smplx joints and every 20th smplx vertex, f64), which the Rust test tests/smplx_default.rs checks
bodykit's f64 forward pass against to 1e-6 m. Rerun it whenever the committed models change.
"""
import argparse, os, subprocess, sys, tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv")
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
if sys.prefix != VENV and os.environ.get("BODYKIT_SMPLX_VENV") != "0":
    py = os.path.join(VENV, "bin", "python")
    if not os.path.exists(py):
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
        subprocess.check_call([py, "-m", "pip", "install", "-q", "numpy", "torch", "smplx"])
    os.execv(py, [py, __file__] + sys.argv[1:])

import numpy as np

MODELS = ["default", "default-female", "default-male"]
BODIES = 4
VERTEX_STEP = 20
FIXTURE = os.path.join(ROOT, "testdata", "train", "smplx_default.npz")


def smplx_forward(path, betas, poses, trans):
    import torch, smplx
    from smplx.utils import Struct

    data = dict(np.load(path))
    # smplx.SMPL uses at most 10 betas unless shapedirs has its full 300 columns: pad with zeros in
    # memory (the file keeps its 20) so that all of the model's betas take part.
    nb, sd = betas.shape[1], data["shapedirs"]
    data["shapedirs"] = np.concatenate([sd, np.zeros(sd.shape[:2] + (300 - sd.shape[2],))], axis=2)
    model = smplx.SMPL(path, data_struct=Struct(**data), num_betas=nb, dtype=torch.float64,
                       batch_size=len(betas))
    assert model.num_betas == nb
    t = lambda x: torch.tensor(x, dtype=torch.float64)
    with torch.no_grad():
        out = model(betas=t(betas), global_orient=t(poses[:, :3]), body_pose=t(poses[:, 3:]),
                    transl=t(trans))
    return out.vertices.numpy(), out.joints[:, :24].numpy()


def main():
    ap = argparse.ArgumentParser()
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    ap.add_argument("--bodykit", default=os.path.join(target, "debug", "bodykit"))
    ap.add_argument("--write-fixture", action="store_true")
    args = ap.parse_args()
    fixture = {}
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for i, name in enumerate(MODELS):
            npz = os.path.join(tmp, name + ".npz")
            subprocess.check_call([args.bodykit, "model", "convert", name, "-o", npz])
            m = np.load(npz)
            nb, k = m["shapedirs"].shape[2], m["kintree_table"].shape[1]
            assert k == 24, f"{name}: {k} joints"
            rng = np.random.default_rng(100 + i)
            betas = rng.standard_normal((BODIES, nb))
            poses = 0.4 * rng.standard_normal((BODIES, 3 * k))
            poses[0] = 0.0
            trans = rng.uniform(-1, 1, (BODIES, 3))
            verts, joints = smplx_forward(npz, betas, poses, trans)
            params = os.path.join(tmp, name + "-params.npz")
            np.savez(params, betas=betas, poses=poses, trans=trans)
            out = os.path.join(tmp, name + "-bodykit.npz")
            subprocess.check_call([args.bodykit, "forward", "--model", name, "--params", params,
                                   "-o", out])
            bk = np.load(out)
            dv = np.abs(bk["vertices"].astype(np.float64) - verts).max()
            dj = np.abs(bk["joints"].astype(np.float64) - joints).max()
            worst = max(worst, dv, dj)
            print(f"{name}: {nb} betas, {len(m['v_template'])} vertices, pose blend shapes "
                  f"{'non-zero' if m['posedirs'].any() else 'zero'}; smplx f64 vs bodykit forward "
                  f"(f32): max |dv| {dv:.2e} m, max |dj| {dj:.2e} m")
            key = name.replace("-", "_")
            fixture.update({f"{key}_betas": betas, f"{key}_poses": poses, f"{key}_trans": trans,
                            f"{key}_joints": joints, f"{key}_vertices": verts[:, ::VERTEX_STEP]})
    if args.write_fixture:
        fixture["vertex_step"] = np.array(VERTEX_STEP)
        np.savez_compressed(FIXTURE, **fixture)
        print("wrote", FIXTURE)
    print(f"max difference over all models (f32 bodykit forward): {worst:.2e} m")


if __name__ == "__main__":
    main()
