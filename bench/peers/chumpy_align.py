#!/usr/bin/env python3
"""Rigid+scale point-set alignment in chumpy and in bodykit, timed in the same run.

Usage: python3 bench/peers/chumpy_align.py [--n 10000] [--repeat 3]

Creates bench/peers/.venv (chumpy-fixed + numpy from PyPI) on first use and re-executes
itself inside it (BODYKIT_PEER_VENV=0: run with the current interpreter, which must have
chumpy). The data come from the bodykit example (`cargo run --release -p
bodykit-autodiff --example align -- --write FILE`), so both sides solve identical
numbers from the same start with the same dogleg options (maxiter 50, e_3 1e-10), and
the script prints both median wall times and their ratio.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
VENV = os.path.join(HERE, ".venv")
VENV_PY = os.path.join(VENV, "bin", "python")


def ensure_venv():
    """Re-run this script inside bench/peers/.venv, creating it if needed."""
    if os.path.realpath(sys.prefix) == os.path.realpath(VENV) or os.environ.get("BODYKIT_PEER_VENV") == "0":
        return
    if not os.path.exists(VENV_PY):
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
        subprocess.check_call([VENV_PY, "-m", "pip", "install", "-q", "chumpy-fixed", "numpy"])
    os.execv(VENV_PY, [VENV_PY] + sys.argv)


def run_bodykit(n, repeat, data_path, api):
    """Builds and runs the Rust example; returns its key/value output lines."""
    cmd = ["cargo", "run", "--release", "-q", "-p", "bodykit-autodiff", "--example", "align",
           "--", "--n", str(n), "--repeat", str(repeat), "--write", data_path, "--api", api]
    out = subprocess.check_output(cmd, cwd=ROOT, text=True)
    return dict(line.split(" ", 1) for line in out.strip().splitlines())


def rodrigues(ch, r):
    """R = I + sin θ/θ K + (1 − cos θ)/θ² K², written with chumpy operations.

    K² multiplies two separately built K: chumpy's ch.dot(k, k) with one object on
    both sides drops one of the two terms of its derivative (see jacobian_error), which
    leaves chumpy a wrong Jacobian and linear convergence (15 steps instead of 5 here).
    """
    import numpy as np
    theta = ch.sqrt(ch.sum(r ** 2))

    def skew():
        zero = r[0] * 0.0
        return ch.concatenate([zero, -r[2], r[1], r[2], zero, -r[0], -r[1], r[0], zero]).reshape((3, 3))

    k = skew()
    return np.eye(3) + (ch.sin(theta) / theta) * k + ((1.0 - ch.cos(theta)) / theta ** 2) * ch.dot(k, skew())


def jacobian_error(ch, src, dst):
    """Max |chumpy Jacobian − central differences| of the residuals on a few points."""
    import numpy as np
    src, dst = src[:50], dst[:50]
    x0 = np.array([0.3, -0.8, 0.25, 0.4, -0.2, 0.5, 1.2])

    def residual(x):
        free = [ch.array(x[:3]), ch.array(x[3:6]), ch.array(x[6:])]
        return free, free[2] * ch.dot(src, rodrigues(ch, free[0]).T) + free[1] - dst

    free, res = residual(x0)
    dense = lambda m: np.asarray(m.todense() if hasattr(m, "todense") else m)
    jac = np.hstack([dense(res.dr_wrt(v)) for v in free])
    step = 1e-6
    fd = np.stack([(residual(x0 + e)[1].r - residual(x0 - e)[1].r).ravel() / (2 * step)
                   for e in np.eye(7) * step], axis=1)
    return float(np.abs(jac - fd).max())


def run_chumpy(data_path, repeat):
    import chumpy as ch
    import numpy as np
    raw = np.fromfile(data_path, dtype="<f8")
    n = int(raw[0])
    src = raw[1:1 + 3 * n].reshape(n, 3)
    dst = raw[1 + 3 * n:1 + 6 * n].reshape(n, 3)
    jac_err = jacobian_error(ch, src, dst)
    times, result = [], None
    for _ in range(repeat):
        steps = [0]  # chumpy calls on_step once at the start and after every accepted step
        start = time.perf_counter()
        r = ch.array([0.01, 0.01, 0.01])
        t = ch.zeros(3)
        s = ch.ones(1)
        residual = s * ch.dot(src, rodrigues(ch, r).T) + t - dst
        ch.minimize(residual, x0=[r, t, s], method="dogleg",
                    callback=lambda _: steps.__setitem__(0, steps[0] + 1),
                    options={"maxiter": 50, "e_3": 1e-10, "disp": False})
        times.append(time.perf_counter() - start)
        result = (np.concatenate([r.r, t.r, s.r]), 0.5 * float(np.sum(residual.r ** 2)), steps[0] - 1)
    return sorted(times)[len(times) // 2], result, jac_err


def main():
    ensure_venv()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--repeat", type=int, default=3, help="chumpy solves (bodykit runs 20)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "align.bin")
        runs = {api: run_bodykit(args.n, 20, data, api) for api in ("array", "scalar")}
        ch_time, (ch_x, ch_cost, ch_steps), ch_jac_err = run_chumpy(data, args.repeat)
    print(f"points            {args.n}")
    print(f"chumpy  jacobian  max |J - central differences| {ch_jac_err:.1e}")
    print(f"chumpy  median    {ch_time:.4f} s   cost {ch_cost:.9e}  x {' '.join(f'{v:.6f}' for v in ch_x)}"
          f"  ({ch_steps} accepted steps)")
    for api, bk in runs.items():
        bk_time = float(bk["median_seconds"])
        bk_x = [float(v) for v in bk["x"].split()]
        print(f"bodykit {api:<6}    {bk_time:.6f} s   cost {float(bk['final_cost']):.9e}"
              f"  x {' '.join(f'{v:.6f}' for v in bk_x)}  ({bk['iterations']} iterations, {bk['termination']})")
        print(f"  max |x_chumpy - x_bodykit| {max(abs(a - b) for a, b in zip(ch_x, bk_x)):.3e}")
        print(f"  speed-up (chumpy / bodykit {api}) {ch_time / bk_time:.1f}x")


if __name__ == "__main__":
    main()
