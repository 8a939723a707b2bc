"""The Kendall distance matrix of many clouds: sphereshape in-process against numpy doing the
same work in the same run, its peak memory, its small-distance accuracy, and the Dask engine
on a 2-worker LocalCluster against in-process.

    python validation/distance_bench.py [--clouds 1000] [--points 10242] [--dask-clouds 300]
        [--out validation/out/distance_bench]

numpy's version of the work (the fastest plain-numpy route): the stacked pre-shapes as one
3k × n matrix X, the Gram matrix G = X Xᵀ (one BLAS product: every pair's 3 × 3
cross-covariance at once), then a batched 3 × 3 SVD of the k(k−1)/2 blocks and
ρ = atan2(√(1 − c²), c) with c = tr Σ. Written from the formulas; it shares no code with the Rust
kernel. The time of each is the minimum of --repeats runs.

Accuracy: a pair at ρ ≈ 1e-7, where 1 − c² cancels: the reference is the residual
‖Q̂ − cP‖ point by point in extended precision (numpy longdouble).

Writes OUT/distance_bench.json and .md; prints the table. Targets (reported): in-process time
≤ numpy's, peak memory ≤ 1 GB, relative error ≤ 1e-8 at ρ ≈ 1e-7, Dask ≤ 1.5× in-process.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np


def clouds(k, n, seed=7):
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(n, 3))
    return [base + 0.05 * rng.normal(size=base.shape) for _ in range(k)]


def preshapes(cs):
    out = []
    for c in cs:
        x = c - c.mean(0)
        out.append(x / np.linalg.norm(x))
    return out


def numpy_matrix(cs):
    """The distance matrix by one Gram product and a batched 3 × 3 SVD (O(3))."""
    k = len(cs)
    X = np.concatenate([p.T for p in preshapes(cs)], axis=0)  # 3k × n
    G = X @ X.T
    iu = np.triu_indices(k, 1)
    blocks = G.reshape(k, 3, k, 3).transpose(0, 2, 1, 3)[iu]  # pairs × 3 × 3
    s = np.linalg.svd(blocks, compute_uv=False)
    c = np.clip(s.sum(axis=1), -1.0, 1.0)
    rho = np.arctan2(np.sqrt(np.maximum(1.0 - c * c, 0.0)), c)
    D = np.zeros((k, k))
    D[iu] = rho
    return D + D.T


def timed(f, repeats):
    best = float("inf")
    out = None
    for _ in range(repeats):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


CHILD = r"""
import sys, time, resource, numpy as np, sphereshape as ss
k, n = int(sys.argv[1]), int(sys.argv[2])
rng = np.random.default_rng(7)
base = rng.normal(size=(n, 3))
cs = [base + 0.05 * rng.normal(size=base.shape) for _ in range(k)]
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = time.perf_counter()
D = ss.distance_matrix(cs)
dt = time.perf_counter() - t
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(dt, before * 1024, after * 1024)
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--clouds", type=int, default=1000)
    ap.add_argument("--points", type=int, default=10242)
    ap.add_argument("--dask-clouds", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "out", "distance_bench"))
    a = ap.parse_args()
    import sphereshape as ss
    from sphereshape import distributed as sd

    os.makedirs(a.out, exist_ok=True)
    cs = clouds(a.clouds, a.points)
    t_ours, D_ours = timed(lambda: ss.distance_matrix(cs), a.repeats)
    t_np, D_np = timed(lambda: numpy_matrix(cs), a.repeats)
    agree = float(np.max(np.abs(D_ours - D_np)))
    # Peak memory of the in-process matrix alone, in a fresh process: the clouds themselves
    # (k × n × 3 doubles, 246 MB at 1,000 × 10,242) plus what the computation adds.
    r = subprocess.run([sys.executable, "-c", CHILD, str(a.clouds), str(a.points)], capture_output=True, text=True)
    dt_child, rss_before, rss_after = (float(x) for x in r.stdout.split())
    # Small distances: ρ ≈ 1e-7.
    rng = np.random.default_rng(3)
    P = rng.normal(size=(a.points, 3))
    Q = P + 1e-7 * rng.normal(size=P.shape)
    ours_small = float(ss.distance_matrix([P, Q])[0, 1])
    p, q = preshapes([P, Q])
    m = p.T @ q
    u, _, vt = np.linalg.svd(m)
    R = u @ vt
    qh = (q @ R.T).astype(np.longdouble)
    pl = p.astype(np.longdouble)
    c = np.sum(pl * qh)
    res = np.sqrt(np.sum((qh - c * pl) ** 2))
    ref = float(np.arctan2(res, c))
    small_rel = abs(ours_small - ref) / ref
    # Dask: 2 workers on this machine against in-process, on --dask-clouds clouds by path.
    dask_row = {}
    try:
        from distributed import Client, LocalCluster

        sub = cs[: a.dask_clouds]
        with tempfile.TemporaryDirectory() as tmp:
            paths = []
            for i, c_ in enumerate(sub):
                pth = os.path.join(tmp, f"c{i}.npy")
                np.save(pth, c_)
                paths.append(pth)
            # Every run gets its own file names (hard links to the same files): Dask names a task
            # by its arguments, so a repeat on the same paths could be served from the results
            # of the previous run still held by the cluster instead of being computed.
            runs = iter(range(10**6))

            def fresh():
                r = next(runs)
                out = []
                for pth in paths:
                    q = f"{pth[:-4]}_{r}.npy"
                    os.link(pth, q)
                    out.append(q)
                return out

            t_in, D_in = timed(lambda: sd.distance_matrix(fresh()), a.repeats)
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, Client(cl) as client:
                sd.distance_matrix(fresh()[:4], client=client)  # warm the workers
                t_d, D_d = timed(lambda: sd.distance_matrix(fresh(), client=client), a.repeats)
            dask_row = {"clouds": len(sub), "in_process_s": t_in, "dask_s": t_d, "ratio": t_d / t_in,
                        "bitwise_equal": bool(np.array_equal(D_in, D_d))}
    except ImportError:
        dask_row = {"skipped": "dask.distributed not installed"}
    res_ = {
        "clouds": a.clouds, "points": a.points, "pairs": a.clouds * (a.clouds - 1) // 2,
        "ours_s": t_ours, "numpy_s": t_np, "ours_over_numpy": t_ours / t_np,
        "max_abs_difference": agree,
        "peak_rss_bytes": rss_after, "rss_added_bytes": rss_after - rss_before, "child_time_s": dt_child,
        "small_rho": ref, "small_rho_relative_error": small_rel,
        "dask": dask_row, "load_average": os.getloadavg(),
    }
    with open(os.path.join(a.out, "distance_bench.json"), "w") as f:
        json.dump(res_, f, indent=1)
    lines = [
        "| measure | value | target |", "|---|---|---|",
        f"| {a.clouds} clouds × {a.points} points ({res_['pairs']} pairs): sphereshape | {t_ours:.2f} s | ≤ numpy |",
        f"| the same work in numpy (Gram product + batched 3 × 3 SVD) | {t_np:.2f} s | |",
        f"| ratio | {t_ours / t_np:.2f} | ≤ 1 |",
        f"| max difference of the two matrices | {agree:.1e} | |",
        f"| peak memory of the in-process matrix (fresh process) | {rss_after / 2**30:.2f} GiB | ≤ 1 GB |",
        f"| relative error at ρ = {ref:.2e} | {small_rel:.1e} | ≤ 1e-8 |",
    ]
    if "ratio" in dask_row:
        lines.append(f"| {dask_row['clouds']} clouds: 2-worker LocalCluster / in-process | {dask_row['dask_s']:.2f} s / {dask_row['in_process_s']:.2f} s = {dask_row['ratio']:.2f} | ≤ 1.5 |")
        lines.append(f"| tiles bitwise equal to in-process | {dask_row['bitwise_equal']} | True |")
    lines.append(f"\nload average during the run: {', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    with open(os.path.join(a.out, "distance_bench.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
