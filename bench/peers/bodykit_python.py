"""bodykit's Python package against smplx, measured side by side in one run.

    python3 bench/peers/bodykit_python.py [--bodykit target/release/bodykit] [--repeats 20]

Creates .venv-torch beside itself (numpy, scipy, torch, smplx, and bodykit built from
crates/py by `pip install`) on first run; BODYKIT_PEER_VENV=0 uses the running Python as it is.
On the default model written by `bodykit model convert default` (smplx's npz layout, shapedirs
zero-padded to smplx's 300 so all 20 betas count), it

1. checks bodykit.torch: torch.autograd.gradcheck in float64, and the gradients of a random
   linear function of vertices and joints against smplx's to 1e-6;
2. times the forward pass at B = 1, 16, 256 (float32, smplx under torch.no_grad), and the
   per-call overhead at B = 1 (the Python layer over the native call, and the native call over
   the Rust evaluation measured from Python with the batch already converted);
3. times forward + backward of bodykit.torch against smplx (B = 16, float32);
4. times bodykit.mosh against `bodykit mosh` on the same C3D file and options.
"""
import argparse, os, subprocess, sys, tempfile, time

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv-torch")
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
if sys.prefix != VENV and os.environ.get("BODYKIT_PEER_VENV") != "0":
    py = os.path.join(VENV, "bin", "python")
    if not os.path.exists(py):
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
        subprocess.check_call([py, "-m", "pip", "install", "-q", "numpy", "scipy", "torch", "smplx"])
    if subprocess.call([py, "-c", "import bodykit"], stderr=subprocess.DEVNULL) != 0:
        subprocess.check_call([py, "-m", "pip", "install", "-q", os.path.join(ROOT, "crates", "py")])
    os.execv(py, [py, __file__] + sys.argv[1:])

import numpy as np
import torch

import bodykit
import bodykit.torch


def smplx_model(path, nb, batch, dtype):
    import smplx
    from smplx.utils import Struct

    data = dict(np.load(path))
    sd = data["shapedirs"]
    data["shapedirs"] = np.concatenate([sd, np.zeros(sd.shape[:2] + (300 - sd.shape[2],))], axis=2)
    return smplx.SMPL(path, data_struct=Struct(**data), num_betas=nb, dtype=dtype, batch_size=batch)


def params(b, nb, dtype, seed=0, grad=False):
    rng = np.random.default_rng(seed)
    arrays = dict(betas=rng.normal(size=(b, nb)), global_orient=rng.normal(scale=0.3, size=(b, 3)),
                  body_pose=rng.normal(scale=0.3, size=(b, 69)), transl=rng.normal(scale=0.5, size=(b, 3)))
    return {k: torch.tensor(v, dtype=dtype, requires_grad=grad) for k, v in arrays.items()}


def best(fn, repeats):
    """Median seconds of `repeats` calls after two warm-up calls."""
    fn(), fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def check_gradients(path, nb):
    ours = bodykit.torch.BodyModel(path)
    p = params(2, nb, torch.float64, seed=1, grad=True)
    ok = torch.autograd.gradcheck(lambda *a: ours(*a).vertices, tuple(p.values()), fast_mode=True,
                                  atol=1e-6, rtol=1e-5)
    print(f"gradcheck (float64, fast mode, vertices): {ok}")
    ok = torch.autograd.gradcheck(lambda *a: ours(*a).joints, tuple(p.values()), atol=1e-6, rtol=1e-5)
    print(f"gradcheck (float64, joints): {ok}")
    theirs = smplx_model(path, nb, 2, torch.float64)
    rng = np.random.default_rng(2)
    wv = torch.tensor(rng.normal(size=(2, ours.body.num_vertices, 3)))
    wj = torch.tensor(rng.normal(size=(2, 24, 3)))
    grads = []
    for model in (ours, theirs):
        q = params(2, nb, torch.float64, seed=1, grad=True)
        out = model(**q)
        ((out.vertices * wv).sum() + (out.joints[:, :24] * wj).sum()).backward()
        grads.append({k: v.grad for k, v in q.items()})
        vertices = out.vertices.detach()
        grads[-1]["vertices"] = vertices
    diff_v = (grads[0]["vertices"] - grads[1]["vertices"]).abs().max().item()
    print(f"vertices bodykit vs smplx (float64): max |diff| {diff_v:.2e} m")
    for k in ("betas", "global_orient", "body_pose", "transl"):
        d = (grads[0][k] - grads[1][k]).abs().max().item()
        scale = grads[1][k].abs().max().item()
        print(f"gradient {k:13s} bodykit vs smplx: max |diff| {d:.2e}, relative to max |grad| "
              f"{scale:.2e}: {d / scale:.1e}")


def time_forward(path, nb, repeats):
    ours = bodykit.BodyModel(path)
    for b in (1, 16, 256):
        p = params(b, nb, torch.float32)
        arrays = {k: v.numpy() for k, v in p.items()}
        theirs = smplx_model(path, nb, b, torch.float32)
        with torch.no_grad():
            t_smplx = best(lambda: theirs(**p), repeats)
        t_ours = best(lambda: ours(**arrays), repeats)
        print(f"forward B={b:3d}: bodykit {t_ours * 1e3:8.3f} ms, smplx {t_smplx * 1e3:8.3f} ms, "
              f"ratio {t_smplx / t_ours:5.2f}x")
        if b == 1:
            native = ours._native
            values = tuple(arrays.values())
            t_native = best(lambda: native.forward(values, "lbs", False), repeats * 10)
            t_layer = best(lambda: ours(**arrays), repeats * 10)
            print(f"per-call at B=1: BodyModel() {t_layer * 1e6:.1f} us, native forward {t_native * 1e6:.1f} us, "
                  f"Python layer {(t_layer - t_native) * 1e6:.1f} us")


def time_backward(path, nb, repeats, b=16):
    ours = bodykit.torch.BodyModel(path)
    theirs = smplx_model(path, nb, b, torch.float32)
    for name, model in (("bodykit.torch", ours), ("smplx", theirs)):
        def step():
            q = params(b, nb, torch.float32, grad=True)
            out = model(**q)
            (out.vertices.sum() + out.joints.sum()).backward()
        print(f"forward+backward B={b} {name:13s}: {best(step, repeats) * 1e3:8.2f} ms")


def time_mosh(cli, c3d, repeats=1):
    opts = ["--frames", "0:240", "--gender", "neutral"]
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        subprocess.check_call([cli, "mosh", c3d, *opts, "-o", os.path.join(tmp, "m.npz")],
                              stderr=subprocess.DEVNULL)
        t_cli = time.perf_counter() - start
    start = time.perf_counter()
    bodykit.mosh(c3d, frames="0:240", gender="neutral", progress=False)
    t_py = time.perf_counter() - start
    print(f"mosh {os.path.basename(c3d)} frames 0:240: bodykit.mosh {t_py:.2f} s, CLI {t_cli:.2f} s")


def main():
    ap = argparse.ArgumentParser()
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    ap.add_argument("--bodykit", default=os.path.join(target, "release", "bodykit"))
    ap.add_argument("--c3d", default=os.path.join(ROOT, "testdata", "mocap", "cmu_85_02.c3d"))
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2, help="torch threads (bodykit: rayon's default)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, {args.threads} threads; bodykit {args.bodykit}")
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "SMPL_NEUTRAL.npz")
        subprocess.check_call([args.bodykit, "model", "convert", "default", "-o", path], stdout=subprocess.DEVNULL)
        nb = bodykit.BodyModel(path).num_betas
        check_gradients(path, nb)
        time_forward(path, nb, args.repeats)
        time_backward(path, nb, args.repeats)
    time_mosh(args.bodykit, args.c3d)


if __name__ == "__main__":
    main()
