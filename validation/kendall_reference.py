#!/usr/bin/env python3
"""Reference values for the Kendall shape-space core (src/kendall/), written as .npy files.

Usage (from the repository root; ~5 s, writes ~95 MB):
    GEOMSTATS_BACKEND=numpy python validation/kendall_reference.py [--out OUT_DIR | OUT_DIR]

OUT_DIR defaults to validation/out/kendall/ (git ignores validation/out). The Rust integration test tests/suite/kendall.rs reads it (or the folder named
by SPHERESHAPE_KENDALL_REFERENCE) and compares; it skips when the folder is absent, and fails then
when SPHERESHAPE_REQUIRE_REFERENCE=1.

Three independent references:

* plain numpy written from the formulas of Mio, Bowers et al., "Parametrization, alignment and shape of spherical surfaces", section 5 (NOT from the Rust code):
  pre-shapes, O(3)/SO(3) alignment from the SVD of P Q^T, rho = atan2(||Q^ - cP||, c), full and
  partial Procrustes distances, geodesic, log, Karcher and full Procrustes (GPA) means, tangent PCA
  through an SVD of the k x 3n data matrix (the Rust code uses the k x k Gram matrix instead);
* scipy.spatial.procrustes, whose disparity is 1 - (tr Sigma)^2 = sin^2 rho in O(3);
* geomstats 2.8.0 (SO(3) only; only at small n, since PreShapeSpace(n, 3) allocates a dense
  (3n) x (3n) matrix), with tight tolerances (max_iter=1000, epsilon=1e-30) for the Frechet mean.

Cases: n = 50 and n = 40,962 (the vertex count of a level-6 icosphere). Clouds: a bumpy ellipsoid
sampled at Fibonacci-sphere points, deformed by random smooth displacement fields (shapes about
0.05-0.2 rad from each other), then randomly rotated, scaled and translated; plus two planar clouds
(z = 0 before a random rotation: det(P Q^T) = 0, its sign is noise) and one mirror image (O(3) and
SO(3) distances differ).

Tiny distances: Q = exp_P(rho v) = cos(rho) P + sin(rho) v with v a unit tangent vector at P that is
centred, orthogonal to P and horizontal (orthogonal to the three rotation directions P A_k, A_k the
skew generators; equivalently P^T v symmetric). Then P Q^T is symmetric positive definite, the
optimal rotation is the identity and the shape distance is exactly rho (a horizontal geodesic is
minimising up to rho = pi/2). Q is then rotated, scaled by the cloud size and translated by O(1)
amounts, which perturbs it by rounding only (~1e-16 relative, so the "exact" rho is exact to
~1e-16 absolute, i.e. 1e-7 relative at rho = 1e-9); the script also reports the numpy value of
2 asin(||P - Q^||/2) from the stored data as a cross-check of that claim, and arccos(tr Sigma),
the paper's formula taken literally, to show its failure.
"""

import argparse
import json
import os
import sys
import time

os.environ.setdefault("GEOMSTATS_BACKEND", "numpy")
for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import numpy as np  # noqa: E402
import scipy  # noqa: E402
from scipy.spatial import procrustes as scipy_procrustes  # noqa: E402

SEED = 20261201
N_MEAN = 11  # shapes in the mean and PCA sets (bench target: mean of 11 shapes)
GROUPS = ("O3", "SO3")
TINY_RHOS = np.logspace(-9, -3, 13)
GEODESIC_T = np.array([0.0, 0.1, 0.25, 0.37, 0.5, 0.75, 0.9, 1.0])
MEAN_TOL = 1e-13  # tighter than the Rust default (1e-12) so the reference is the more converged


# ----------------------------------------------------------------------------- formulas


def preshape(x):
    """(X - 1 xbar^T) / ||X - 1 xbar^T||_F for an n x 3 array."""
    xc = x - x.mean(axis=0)
    return xc / np.linalg.norm(xc)


def align(p, q, group):
    """Optimal U over O(3) or SO(3) for pre-shapes p, q (n x 3): returns (Q^, c, U).

    M = P Q^T (3 x n notation) = p.T @ q; SVD M = V1 S V2^T; U = V1 V2^T, and for SO(3) the column
    of V1 of the smallest singular value is negated when det(V1) det(V2) < 0. q^_i = U q_i.
    """
    v1, s, v2t = np.linalg.svd(p.T @ q)
    if group == "SO3" and np.linalg.det(v1) * np.linalg.det(v2t) < 0:
        v1 = v1.copy()
        v1[:, -1] *= -1  # numpy sorts singular values descending: the last is the smallest
        s = s.copy()
        s[-1] *= -1
    u = v1 @ v2t
    return q @ u.T, float(s.sum()), u


def rho_of(p, qh, c):
    return float(np.arctan2(np.linalg.norm(qh - c * p), c))


def distances(p, q, group):
    qh, c, _ = align(p, q, group)
    rho = rho_of(p, qh, c)
    return rho, np.sin(rho), 2 * np.sin(rho / 2)


def sphere_log(p, q):
    c = float(np.sum(p * q))
    w = q - c * p
    s = np.linalg.norm(w)
    if s == 0:
        return np.zeros_like(p)
    return np.arctan2(s, c) / s * w


def sphere_exp(p, v):
    t = np.linalg.norm(v)
    if t == 0:
        return p.copy()
    return np.cos(t) * p + np.sin(t) / t * v


def geodesic(p, q, group, ts):
    qh, c, _ = align(p, q, group)
    w = qh - c * p
    s = np.linalg.norm(w)
    rho = np.arctan2(s, c)
    u = w / s if s > 0 else np.zeros_like(p)
    return np.stack([np.cos(rho * t) * p + np.sin(rho * t) * u for t in ts])


def initial_mean(ps, group):
    mu0 = ps[0]
    m = sum(align(mu0, q, group)[0] for q in ps) / len(ps)
    return m / np.linalg.norm(m)


def karcher_mean(ps, group, tol=MEAN_TOL, max_iter=1000):
    """Gradient descent mu <- exp_mu(h mean_i log_mu(Q^_i)), re-aligning at every step; the step h
    is halved (and retried) while the tangent-mean norm would grow, doubled back towards 1 after."""

    def grad(mu):
        logs = [sphere_log(mu, align(mu, q, group)[0]) for q in ps]
        g = sum(logs) / len(ps)
        return g, np.linalg.norm(g)

    mu = initial_mean(ps, group)
    g, gn = grad(mu)
    it, step = 0, 1.0
    while gn > tol and it < max_iter:
        cand = sphere_exp(mu, step * g)
        cand /= np.linalg.norm(cand)
        gc, gcn = grad(cand)
        if gcn > gn:
            step /= 2
            if step < 2.0**-30:
                break
            continue
        mu, g, gn, it, step = cand, gc, gcn, it + 1, min(1.0, 2 * step)
    rhos = np.array([distances(mu, q, group)[0] for q in ps])
    return mu, it, gn, rhos


def gpa_mean(ps, group, tol=MEAN_TOL, max_iter=1000):
    """Full Procrustes mean: mu <- normalise(mean_i c_i Q^_i), c_i = <mu, Q^_i>."""
    mu = initial_mean(ps, group)
    for it in range(max_iter + 1):
        fits = [align(mu, q, group) for q in ps]
        w = sum(c * (qh - c * mu) for qh, c, _ in fits) / len(ps)
        if np.linalg.norm(w) <= tol or it == max_iter:
            break
        m = sum(c * qh for qh, c, _ in fits) / len(ps)
        mu = m / np.linalg.norm(m)
    rhos = np.array([distances(mu, q, group)[0] for q in ps])
    return mu, it, np.linalg.norm(w), rhos


def tangent_pca(ps, mu, group):
    """SVD of the centred k x 3n matrix of logs: eigenvalues s^2/k, modes = rows of V^T."""
    v = np.stack([sphere_log(mu, align(mu, q, group)[0]).ravel() for q in ps])
    v = v - v.mean(axis=0)
    _, s, vt = np.linalg.svd(v, full_matrices=False)
    lam = s**2 / len(ps)
    keep = lam > 1e-12 * lam[0]
    keep[len(ps) - 1 :] = False
    return lam[keep], vt[keep].reshape(-1, mu.shape[0], 3), float(np.sum(v * v) / len(ps))


# ----------------------------------------------------------------------------- data


def fibonacci_sphere(n):
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    r = np.sqrt(1 - z * z)
    phi = np.pi * (3 - np.sqrt(5)) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def random_rotation(rng):
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q


def smooth_field(x, rng, amp):
    """Random smooth displacement: a random quadratic polynomial in the coordinates per axis."""
    feats = np.stack([x[:, 0], x[:, 1], x[:, 2], x[:, 0] ** 2, x[:, 1] ** 2, x[:, 2] ** 2,
                      x[:, 0] * x[:, 1], x[:, 1] * x[:, 2], x[:, 2] * x[:, 0]], axis=1)
    return amp * feats @ rng.standard_normal((9, 3)) / 3


def make_clouds(n, rng):
    s = fibonacci_sphere(n)
    base = s * np.array([1.0, 0.7, 0.5]) * (1 + 0.2 * np.sin(3 * s[:, :1]) * np.cos(2 * s[:, 1:2]))
    clouds = []
    for _ in range(N_MEAN):
        x = base + smooth_field(base, rng, 0.3) + 1e-3 * rng.standard_normal((n, 3))
        clouds.append(x)
    for _ in range(2):  # planar clouds
        x = base + smooth_field(base, rng, 0.08)
        x[:, 2] = 0.0
        clouds.append(x)
    mirror = clouds[3] * np.array([-1.0, 1.0, 1.0])
    clouds.append(mirror)
    out = []
    for x in clouds:
        r = random_rotation(rng)
        out.append(rng.uniform(0.5, 2.0) * x @ r.T + rng.uniform(-2, 2, size=3))
    return np.stack(out)


def horizontal_unit_tangent(p, rng):
    v = rng.standard_normal(p.shape)
    v -= v.mean(axis=0)
    v -= np.sum(v * p) * p
    gens = []
    for a, b in ((0, 1), (1, 2), (0, 2)):
        m = np.zeros((3, 3))
        m[a, b], m[b, a] = 1.0, -1.0
        gens.append((p @ m).ravel())
    w = np.stack(gens, axis=1)
    coef, *_ = np.linalg.lstsq(w, v.ravel(), rcond=None)
    v = (v.ravel() - w @ coef).reshape(p.shape)
    v /= np.linalg.norm(v)
    asym = p.T @ v - v.T @ p
    assert np.abs(asym).max() < 1e-13 and abs(np.sum(v * p)) < 1e-13, "v is not horizontal"
    return v


# ----------------------------------------------------------------------------- geomstats


def geomstats_reference(ps, ts):
    import geomstats
    from geomstats.geometry.pre_shape import PreShapeSpace
    from geomstats.learning.frechet_mean import FrechetMean

    n = ps.shape[1]
    space = PreShapeSpace(n, 3)
    space.equip_with_group_action("rotations")
    space.equip_with_quotient()
    shape_space = space.quotient
    metric = shape_space.metric
    dist = np.array([float(metric.dist(ps[0], q)) for q in ps])
    geo = np.asarray(metric.geodesic(initial_point=ps[0], end_point=ps[1])(ts))
    t0 = time.perf_counter()
    fm = FrechetMean(shape_space)
    fm.set(max_iter=1000, epsilon=1e-30)
    fm.fit(ps[:N_MEAN])
    mean = np.asarray(fm.estimate_)
    return {"dist": dist, "geodesic": geo, "mean": mean, "version": geomstats.__version__,
            "mean_seconds": time.perf_counter() - t0}


# ----------------------------------------------------------------------------- main


def run_case(name, n, rng, out, summary):
    d = os.path.join(out, name)
    os.makedirs(d, exist_ok=True)
    save = lambda key, arr: np.save(os.path.join(d, key + ".npy"), np.ascontiguousarray(arr, dtype=np.float64))  # noqa: E731
    clouds = make_clouds(n, rng)
    ps = np.stack([preshape(x) for x in clouds])
    m = len(ps)
    save("clouds", clouds)
    save("preshapes", ps)
    info = {"n": n, "clouds": m, "mean_set": N_MEAN}

    for g in GROUPS:
        dm = np.zeros((3, m, m))
        for i in range(m):
            for j in range(m):
                if i != j:
                    dm[:, i, j] = distances(ps[i], ps[j], g)
        save(f"dist_{g}", dm)
    # scipy: disparity = 1 - (tr Sigma)^2 = sin^2 rho in O(3).
    disp = np.array([scipy_procrustes(clouds[0], x)[2] for x in clouds])
    save("scipy_disparity", disp)
    dm = np.load(os.path.join(d, "dist_O3.npy"))
    info["numpy_vs_scipy_sin2"] = float(np.abs(np.sin(dm[0, 0]) ** 2 - disp).max())
    info["o3_so3_mirror_rho"] = [float(dm[0, 3, m - 1]),
                                 float(np.load(os.path.join(d, "dist_SO3.npy"))[0, 3, m - 1])]

    save("geodesic_t", GEODESIC_T)
    for g in GROUPS:
        for j in (1, m - 1):
            save(f"geodesic_{g}_{j}", geodesic(ps[0], ps[j], g, GEODESIC_T))
        save(f"log_{g}", sphere_log(ps[0], align(ps[0], ps[1], g)[0]))

    means = {}
    for g in GROUPS:
        t0 = time.perf_counter()
        mu, it, gn, rhos = karcher_mean(ps[:N_MEAN], g)
        info[f"karcher_{g}"] = {"iterations": it, "gradient_norm": gn,
                                "seconds": time.perf_counter() - t0, "max_rho": float(rhos.max())}
        save(f"karcher_{g}", mu)
        save(f"karcher_{g}_rho", rhos)
        means[g] = mu
        mu2, it2, gn2, rhos2 = gpa_mean(ps[:N_MEAN], g)
        info[f"gpa_{g}"] = {"iterations": it2, "gradient_norm": gn2}
        save(f"gpa_{g}", mu2)
        save(f"gpa_{g}_rho", rhos2)
        info[f"karcher_vs_gpa_rho_{g}"] = distances(mu, mu2, g)[0]
        lam, modes, total = tangent_pca(ps[:N_MEAN], mu, g)
        save(f"pca_{g}_eigenvalues", lam)
        save(f"pca_{g}_modes", modes)
        save(f"pca_{g}_total", np.array([total]))

    # Tiny distances.
    base = clouds[0]
    p = preshape(base)
    v = horizontal_unit_tangent(p, rng)
    size = np.linalg.norm(base - base.mean(axis=0))
    tiny = []
    for rho in TINY_RHOS:
        q = np.cos(rho) * p + np.sin(rho) * v
        r = random_rotation(rng)
        tiny.append(size * q @ r.T + rng.uniform(-1, 1, size=3))
    tiny = np.stack(tiny)
    save("tiny_base", base)
    save("tiny_clouds", tiny)
    save("tiny_rho", TINY_RHOS)
    atan2_v, asin_v, acos_v = [], [], []
    for q in tiny:
        qh, c, _ = align(p, preshape(q), "O3")
        atan2_v.append(rho_of(p, qh, c))
        asin_v.append(2 * np.arcsin(np.linalg.norm(p - qh) / 2))
        acos_v.append(np.arccos(np.clip(c, -1, 1)))
    save("tiny_rho_numpy_atan2", np.array(atan2_v))
    save("tiny_rho_numpy_asin", np.array(asin_v))
    save("tiny_rho_numpy_arccos", np.array(acos_v))
    rel = lambda a: np.abs(np.array(a) - TINY_RHOS) / TINY_RHOS  # noqa: E731
    info["tiny"] = {"rho": TINY_RHOS.tolist(), "numpy_atan2_rel": rel(atan2_v).tolist(),
                    "numpy_asin_rel": rel(asin_v).tolist(), "numpy_arccos_rel": rel(acos_v).tolist()}

    if n <= 200:
        t0 = time.perf_counter()
        gsr = geomstats_reference(ps, GEODESIC_T)
        save("geomstats_dist_SO3", gsr["dist"])
        save("geomstats_geodesic_SO3_1", gsr["geodesic"])
        save("geomstats_karcher_SO3", gsr["mean"])
        ref = np.load(os.path.join(d, "dist_SO3.npy"))[0, 0]
        mu_np = means["SO3"]
        info["geomstats"] = {
            "version": gsr["version"],
            "seconds": time.perf_counter() - t0,
            "numpy_vs_geomstats_dist": float(np.abs(ref - gsr["dist"]).max()),
            "numpy_vs_geomstats_geodesic": float(np.abs(
                np.load(os.path.join(d, "geodesic_SO3_1.npy")) - gsr["geodesic"]).max()),
            "numpy_vs_geomstats_mean_rho": distances(mu_np, preshape(gsr["mean"]), "SO3")[0],
        }
    summary[name] = info


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out_dir", nargs="?", help="output folder (same as --out)")
    ap.add_argument("--out", default=os.path.join(here, "out", "kendall"),
                    help="output folder (default: validation/out/kendall)")
    args = ap.parse_args()
    out = args.out_dir or args.out
    os.makedirs(out, exist_ok=True)
    rng = np.random.default_rng(SEED)
    summary = {"seed": SEED, "numpy": np.__version__, "scipy": scipy.__version__}
    for name, n in (("n50", 50), ("n40962", 40962)):
        t0 = time.perf_counter()
        run_case(name, n, rng, out, summary)
        print(f"{name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
