"""Time smplx (torch CPU, 2 threads) against bodykit's batched f32 forward on the same model and batch.

    python3 bench/peers/smplx_forward.py [--batch 256] [--skip-bodykit] [--model-type smplx]

Creates .venv beside itself (numpy, torch, smplx) on first run. Writes a full-size random model
(6890 vertices, 24 joints, 10 betas, 207 pose blend shapes, 4 influences per vertex; with
--model-type smplx an SMPL-X v1.0 layout: 10475 vertices, 55 joints, 10 betas + 10 expressions,
486 pose blend shapes, hand PCA and landmarks, smplx called with its default 6 PCA components per
hand) as an smplx-layout .npz, runs `cargo bench --bench smpl_forward` on that file (BODYKIT_BENCH_MODEL), reads criterion's
estimate, times smplx.SMPL on the same file and batch, and prints bodies/s of both and their ratio.
"""
import argparse, json, os, subprocess, sys, tempfile, time

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv")
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
if sys.prefix != VENV and os.environ.get("BODYKIT_PEER_VENV") != "0":
    py = os.path.join(VENV, "bin", "python")
    if not os.path.exists(py):
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
        subprocess.check_call([py, "-m", "pip", "install", "-q", "numpy", "torch", "smplx"])
    os.execv(py, [py, __file__] + sys.argv[1:])

import numpy as np

PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]


def smplx_parents():
    """SMPL-X's tree: SMPL's 22 body joints, jaw and eyes under the head, 15 joints per hand."""
    parents = PARENTS[:22] + [15, 15, 15]
    for wrist in (20, 21):
        for chain in range(5):
            for link in range(3):
                parents.append(wrist if link == 0 else len(parents) - 1)
    return parents


def make_model(path, n=6890, k=24, nb=10, seed=0, parents=PARENTS, extra=None):
    rng = np.random.default_rng(seed)
    weights = np.zeros((n, k))
    for v in range(n):
        first = v * k // n
        for i in range(4):
            weights[v, (first + 5 * i) % k] += 1.0 + rng.uniform(-1, 1)
    weights /= weights.sum(1, keepdims=True)
    jr = np.zeros((k, n))
    for j in range(k):
        jr[j, [(j * 283 + i * 37) % n for i in range(20)]] = 0.05
    kintree = np.array([[4294967295 if p < 0 else p for p in parents], range(k)], dtype=np.int64)
    np.savez(path, **(extra or {}), v_template=rng.uniform(-1, 1, (n, 3)) * [0.4, 0.9, 0.2],
             f=np.array([[i, i + 1, i + 2] for i in range(0, n - 2, 2)], dtype=np.int64),
             shapedirs=0.01 * rng.uniform(-1, 1, (n, 3, nb)), posedirs=0.001 * rng.uniform(-1, 1, (n, 3, 9 * (k - 1))),
             J_regressor=jr, weights=weights, kintree_table=kintree)


def bodykit_rate(model_path, batch):
    env = dict(os.environ, BODYKIT_BENCH_MODEL=model_path)
    subprocess.check_call(["cargo", "bench", "-p", "bodykit-benches", "--bench", "smpl_forward", "--",
                           "--warm-up-time", "1", "--measurement-time", "3", f"smpl_forward_f32/{batch}$"],
                          cwd=ROOT, env=env)
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    est = json.load(open(os.path.join(target, "criterion", "smpl_forward_f32", str(batch), "new", "estimates.json")))
    return batch / (est["mean"]["point_estimate"] * 1e-9)


def make_smplx_model(path):
    rng = np.random.default_rng(3)
    n = 10475
    f = np.array([[i, i + 1, i + 2] for i in range(0, n - 2, 2)], dtype=np.int64)
    extra = {"lmk_faces_idx": rng.integers(0, len(f), 51), "lmk_bary_coords": np.full((51, 3), 1 / 3)}
    for side in "lr":
        extra["hands_components" + side] = np.linalg.qr(rng.standard_normal((45, 45)))[0]
        extra["hands_mean" + side] = 0.1 * rng.standard_normal(45)
    make_model(path, n=n, k=55, nb=20, parents=smplx_parents(), extra=extra)


def smplx_rate(model_path, batch, model_type, repeats=10):
    import torch, smplx
    from smplx.utils import Struct

    torch.set_num_threads(2)
    rng = np.random.default_rng(1)
    t = lambda x: torch.tensor(x, dtype=torch.float32)
    betas, trans = t(rng.uniform(-2, 2, (batch, 10))), t(rng.uniform(-1, 1, (batch, 3)))
    if model_type == "smplx":
        model = smplx.SMPLX(model_path=model_path, ext="npz", batch_size=batch, dtype=torch.float32)
        kw = {"global_orient": t(rng.uniform(-.5, .5, (batch, 3))), "body_pose": t(rng.uniform(-.5, .5, (batch, 63))),
              "left_hand_pose": t(rng.uniform(-.5, .5, (batch, 6))), "right_hand_pose": t(rng.uniform(-.5, .5, (batch, 6))),
              "jaw_pose": t(rng.uniform(-.5, .5, (batch, 3))), "leye_pose": t(rng.uniform(-.5, .5, (batch, 3))),
              "reye_pose": t(rng.uniform(-.5, .5, (batch, 3))), "expression": t(rng.uniform(-2, 2, (batch, 10)))}
        run = lambda: model(betas=betas, transl=trans, **kw)
    else:
        data = dict(np.load(model_path))
        model = smplx.SMPL(model_path="", data_struct=Struct(**data), batch_size=batch, dtype=torch.float32)
        poses = t(rng.uniform(-.5, .5, (batch, 72)))
        run = lambda: model(betas=betas, global_orient=poses[:, :3], body_pose=poses[:, 3:], transl=trans)
    with torch.no_grad():
        for _ in range(2):
            run()
        start = time.perf_counter()
        for _ in range(repeats):
            run()
        return batch * repeats / (time.perf_counter() - start)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--skip-bodykit", action="store_true")
    ap.add_argument("--model-type", choices=["smpl", "smplx"], default="smpl")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bench_model.npz")
        (make_smplx_model if args.model_type == "smplx" else make_model)(path)
        ours = None if args.skip_bodykit else bodykit_rate(path, args.batch)
        theirs = smplx_rate(path, args.batch, args.model_type)
    print(f"{args.model_type}, batch {args.batch}: smplx (torch CPU, 2 threads) {theirs:,.0f} bodies/s")
    if ours is not None:
        print(f"batch {args.batch}: bodykit f32                 {ours:,.0f} bodies/s")
        print(f"ratio bodykit / smplx: {ours / theirs:.2f}x")


if __name__ == "__main__":
    main()
