"""Independent references of the per-vertex tests and the covariate models of sphereshape
(docs/study.md, "Where do the groups differ"), written from the formulas with numpy, scipy and
statsmodels, never from the Rust code:

- Hotelling's T² (pooled covariance, ``n_a n_b / n · dᵀ S⁻¹ d``) and the normal-displacement t
  (mean-mesh normals recomputed here) at every vertex: equal to 1e-10 relative;
- the uncorrected and max-statistic (family-wise) permutation p-values: within their Monte
  Carlo error (4.5 standard errors of the difference, our own numpy permutations);
- Benjamini–Hochberg q-values: statsmodels ``multipletests(method="fdr_bh")``, to 1e-12;
- TFCE (Smith & Nichols 2009, H = 2, E = 1, extents the vertex areas): the integral as a sum over
  the distinct values with one ``scipy.sparse.csgraph.connected_components`` per value, to 1e-10;
- Procrustes coordinates (orthogonal Procrustes by numpy's SVD, mean-size scaling): to 1e-10;
- local frames (``local_radius``): every member's point after the rigid fit (numpy's SVD, proper
  rotation) of its geodesic neighbourhood (scipy's Dijkstra on the mean's edges, weights
  ``a_w (1 − (d/ρ)²)²``, ``ρ = r √area``) onto the mean's, and T² and t on them: to 1e-10;
- the linear model (statsmodels OLS: the term's coefficient and t; F by ``compare_f_test``): to
  1e-10, Freedman–Lane p-values within Monte Carlo error;
- PERMANOVA with covariates (Gower's centred matrix and hat matrices: sequential and marginal
  sums of squares, F, R²): to 1e-10, p-values within Monte Carlo error;
- compactness and generalization (explicit leave-one-out PCA by SVD in 3·#V dimensions): to
  1e-10; specificity within Monte Carlo error.

Prints one line per check and a FAIL line for any disagreement; exit 1 on failure.
Usage: python validation/vertex_reference.py
"""

import sys

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
import statsmodels.api as sm
from statsmodels.stats.multitest import multipletests

import sphereshape as ss

FAILS = []


def report(name, ok, detail):
    print(f"{'ok  ' if ok else 'FAIL'} {name}: {detail}")
    if not ok:
        FAILS.append(name)


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1.0)))


def mc_ok(p1, p2, n1, n2, k=4.5):
    """Whether two permutation p-values agree within k standard errors of their difference."""
    p = np.clip((np.asarray(p1) + np.asarray(p2)) / 2, 1.0 / max(n1, n2), 1.0)
    se = np.sqrt(p * (1 - p) * (1.0 / n1 + 1.0 / n2)) + 1.0 / min(n1, n2)
    z = np.abs(np.asarray(p1) - np.asarray(p2)) / se
    return bool(np.all(z <= k)), float(np.max(z))


def planted(level=2, na=5, nb=7, amp=0.06, seed=0):
    V, F = ss.icosphere(level)
    rng = np.random.default_rng(seed)
    pts = []
    ang = np.arccos(np.clip(V[:, 2], -1, 1))
    bump = np.where(ang < 0.6, 0.5 * (1 + np.cos(np.pi * ang / 0.6)), 0.0)
    for i in range(na + nb):
        r = 1.0 + (amp * bump if i >= na else np.zeros_like(bump))
        pts.append(V * r[:, None] + 0.02 * rng.standard_normal(V.shape))
    groups = ["a"] * na + ["b"] * nb
    return V, F, pts, groups


def vertex_normals(X, F):
    n = np.zeros_like(X)
    c = np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]])
    for k in range(3):
        np.add.at(n, F[:, k], c)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def vertex_areas(X, F):
    a = np.zeros(len(X))
    c = np.linalg.norm(np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]]), axis=1) / 6
    for k in range(3):
        np.add.at(a, F[:, k], c)
    return a


def statistics(P, labels, nu):
    """T² and t at every vertex from the definitions (P: N × V × 3)."""
    a, b = P[labels == 0], P[labels == 1]
    na, nb, n = len(a), len(b), len(P)
    d = b.mean(0) - a.mean(0)
    ca, cb = a - a.mean(0), b - b.mean(0)
    W = np.einsum("ivk,ivl->vkl", ca, ca) + np.einsum("ivk,ivl->vkl", cb, cb)
    S = W / (n - 2)
    t2 = na * nb / n * np.einsum("vk,vk->v", d, np.linalg.solve(S, d[..., None])[..., 0])
    sa, sb = np.einsum("ivk,vk->iv", ca, nu), np.einsum("ivk,vk->iv", cb, nu)
    s2 = ((sa**2).sum(0) + (sb**2).sum(0)) / (n - 2)
    t = np.einsum("vk,vk->v", d, nu) / np.sqrt(s2 * (1 / na + 1 / nb))
    return t2, t


def tfce_reference(f, X, F, H=2.0, E=1.0):
    """TFCE as a sum over the distinct values of each sign: at each, the components of the
    vertices at or above it (connected_components on the edges among them)."""
    n = len(f)
    area = vertex_areas(X, F)
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    out = np.zeros(n)
    for sign in (1.0, -1.0):
        g = np.maximum(sign * f, 0.0)
        vals = np.unique(g[g > 0])[::-1]
        lows = np.append(vals[1:], 0.0)
        for hi, lo in zip(vals, lows):
            on = g >= hi
            keep = on[e[:, 0]] & on[e[:, 1]]
            A = sp.coo_matrix((np.ones(keep.sum()), (e[keep, 0], e[keep, 1])), shape=(n, n))
            _, lab = connected_components(A, directed=False)
            ext = np.bincount(lab[on], weights=area[on], minlength=n)
            piece = ext[lab] ** E * (hi ** (H + 1) - lo ** (H + 1)) / (H + 1)
            out[on] += sign * piece[on]
    return out


def check_vertex():
    V, F, pts, groups = planted()
    labels = np.array([0 if g == "a" else 1 for g in groups])
    P = np.array(pts)
    mean = P.mean(0)
    perms = 2000
    r = ss.two_sample_tests(pts, mean, F, groups, permutations=perms, seed=5)
    nu = vertex_normals(mean, F)
    report("mean-mesh normals", rel(r["normals"], nu) < 1e-12, f"max rel {rel(r['normals'], nu):.2e}")
    t2, t = statistics(P, labels, nu)
    report("Hotelling T² per vertex", rel(r["hotelling"]["statistic"], t2) < 1e-10,
           f"max rel {rel(r['hotelling']['statistic'], t2):.2e} over {len(V)} vertices")
    report("normal displacement t per vertex", rel(r["normal"]["statistic"], t) < 1e-10,
           f"max rel {rel(r['normal']['statistic'], t):.2e}")
    d = P[labels == 1].mean(0) - P[labels == 0].mean(0)
    report("mean difference and effect", rel(r["difference"], d) < 1e-10 and rel(r["effect"], np.einsum("vk,vk->v", d, nu)) < 1e-10,
           f"max rel {rel(r['difference'], d):.2e}")
    for m in ("hotelling", "normal"):
        q = multipletests(r[m]["p"], method="fdr_bh")[1]
        report(f"BH q-values ({m}) vs statsmodels", rel(r[m]["q"], q) < 1e-12, f"max diff {rel(r[m]['q'], q):.2e}")
    tf = tfce_reference(np.sqrt(r["hotelling"]["statistic"]), mean, F)
    report("TFCE of T (=√T²)", rel(r["hotelling"]["tfce"], tf) < 1e-10, f"max rel {rel(r['hotelling']['tfce'], tf):.2e}")
    tf = tfce_reference(r["normal"]["statistic"], mean, F)
    report("TFCE of t (signed)", rel(r["normal"]["tfce"], tf) < 1e-10, f"max rel {rel(r['normal']['tfce'], tf):.2e}")
    tf_direct = ss.tfce(r["normal"]["statistic"], mean, F)
    report("tfce() on its own", rel(tf_direct, tf) < 1e-10, f"max rel {rel(tf_direct, tf):.2e}")
    # Our own permutations: uncorrected and max-statistic p-values.
    rng = np.random.default_rng(123)
    cnt_t2 = np.zeros(len(V))
    cnt_t = np.zeros(len(V))
    mx_t2, mx_t = [], []
    ref_perms = 2000
    for _ in range(ref_perms):
        lp = rng.permutation(labels)
        a, b = statistics(P, lp, nu)
        cnt_t2 += a >= t2 * (1 - 1e-12)
        cnt_t += np.abs(b) >= np.abs(t) * (1 - 1e-12)
        mx_t2.append(a.max())
        mx_t.append(np.abs(b).max())
    p_t2 = (1 + cnt_t2) / (1 + ref_perms)
    p_t = (1 + cnt_t) / (1 + ref_perms)
    fwe_t2 = (1 + (np.array(mx_t2)[None, :] >= t2[:, None] * (1 - 1e-12)).sum(1)) / (1 + ref_perms)
    fwe_t = (1 + (np.array(mx_t)[None, :] >= np.abs(t)[:, None] * (1 - 1e-12)).sum(1)) / (1 + ref_perms)
    for name, ours, ref in (("p T²", r["hotelling"]["p"], p_t2), ("p t", r["normal"]["p"], p_t),
                            ("p_fwe T²", r["hotelling"]["p_fwe"], fwe_t2), ("p_fwe t", r["normal"]["p_fwe"], fwe_t)):
        ok, z = mc_ok(ours, ref, perms, ref_perms)
        report(f"permutation {name} within Monte Carlo error", ok, f"max |z| {z:.2f}")
    # Procrustes coordinates against numpy's SVD.
    rng = np.random.default_rng(7)
    clouds = []
    for p in pts:
        Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        Q = Q * np.sign(np.linalg.det(Q))
        clouds.append(2.5 * p @ Q.T + rng.standard_normal(3))
    mu = pts[0]
    got, gmean = ss.procrustes_coordinates(clouds, mu, "so3", True)
    m0 = mu - mu.mean(0)
    m0 = m0 / np.linalg.norm(m0)
    sizes = [np.linalg.norm(c - c.mean(0)) for c in clouds]
    ref = []
    for c in clouds:
        x = c - c.mean(0)
        x = x / np.linalg.norm(x)
        U, _, Vt = np.linalg.svd(m0.T @ x)
        D = np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))])
        R = U @ D @ Vt
        ref.append(np.mean(sizes) * x @ R.T)
    report("Procrustes coordinates (SO(3), scaled) vs numpy SVD", rel(got, np.array(ref)) < 1e-10,
           f"max rel {rel(got, np.array(ref)):.2e}; mean {rel(gmean, np.mean(sizes) * m0):.2e}")


def local_frames(P, M, F, r):
    """Every member's point at every vertex after the weighted rigid fit of its geodesic
    neighbourhood onto the mean's (P: N × V × 3, M: V × 3)."""
    from scipy.sparse.csgraph import dijkstra
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    w = np.linalg.norm(M[e[:, 0]] - M[e[:, 1]], axis=1)
    G = sp.coo_matrix((w, (e[:, 0], e[:, 1])), shape=(len(M), len(M))).tocsr()
    a = vertex_areas(M, F)
    rho = r * np.sqrt(a.sum())
    D = dijkstra(G, directed=False, limit=rho)
    out = np.empty_like(P)
    for v in range(len(M)):
        idx = np.where(D[v] < rho)[0]
        wt = a[idx] * (1 - (D[v, idx] / rho) ** 2) ** 2
        cm = wt @ M[idx] / wt.sum()
        for i in range(len(P)):
            ci = wt @ P[i, idx] / wt.sum()
            H = (wt[:, None] * (M[idx] - cm)).T @ (P[i, idx] - ci)
            U, _, Vt = np.linalg.svd(H)
            R = U @ np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))]) @ Vt
            out[i, v] = cm + R @ (P[i, v] - ci)
    return out


def check_local_frames():
    V, F, pts, groups = planted(level=2)
    labels = np.array([0 if g == "a" else 1 for g in groups])
    r0 = ss.vertex_tests(pts, F, groups, permutations=0, tfce=False)
    r1 = ss.vertex_tests(pts, F, groups, permutations=0, tfce=False, local_radius=0.3)
    ref = local_frames(r0["points"], r0["mean"], F, 0.3)
    report("local frames (r = 0.3) vs numpy SVD and scipy Dijkstra", rel(r1["points"], ref) < 1e-10,
           f"max rel {rel(r1['points'], ref):.2e}")
    t2, t = statistics(ref, labels, vertex_normals(r0["mean"], F))
    report("T² and t in local frames", rel(r1["hotelling"]["statistic"], t2) < 1e-10 and rel(r1["normal"]["statistic"], t) < 1e-10,
           f"max rel {max(rel(r1['hotelling']['statistic'], t2), rel(r1['normal']['statistic'], t)):.2e}")


def design_matrix(cols):
    X = [np.ones(len(next(iter(cols.values()))))]
    spans = {}
    for name, v in cols.items():
        v = np.asarray(v)
        start = len(X)
        if v.dtype.kind in "biuf":
            X.append(v.astype(float))
        else:
            levels = list(dict.fromkeys(v.tolist()))
            for l in levels[1:]:
                X.append((v == l).astype(float))
        spans[name] = list(range(start, len(X)))
    return np.array(X).T, spans


def check_linear_model():
    rng = np.random.default_rng(3)
    n, m = 20, 30
    age = rng.uniform(20, 80, n)
    grp = np.array(["a", "b"] * (n // 2))
    site = np.array(["x", "y", "z", "x", "y"] * (n // 5))
    Y = 1 + 0.04 * age[:, None] * (np.arange(m) < 15) + 0.5 * rng.standard_normal((n, m))
    design = {"group": grp, "age": age, "site": site}
    X, spans = design_matrix(design)
    perms = 2000
    for term in ("age", "site"):
        r = ss.linear_model(Y, design, term, permutations=perms, seed=2)
        cols = spans[term]
        Xr = np.delete(X, cols, axis=1)
        stat, coef = [], []
        for k in range(m):
            full = sm.OLS(Y[:, k], X).fit()
            if len(cols) == 1:
                stat.append(full.tvalues[cols[0]])
            else:
                stat.append(full.compare_f_test(sm.OLS(Y[:, k], Xr).fit())[0])
            coef.append(full.params[cols])
        report(f"linear model {term}: statistic vs statsmodels", rel(r["statistic"], stat) < 1e-10,
               f"max rel {rel(r['statistic'], stat):.2e} ({'t' if r['is_t'] else 'F'})")
        report(f"linear model {term}: coefficients vs statsmodels", rel(r["coefficients"], np.array(coef)) < 1e-10,
               f"max rel {rel(r['coefficients'], np.array(coef)):.2e}")
        q = multipletests(r["p"], method="fdr_bh")[1]
        report(f"linear model {term}: BH q", rel(r["q"], q) < 1e-12, f"{rel(r['q'], q):.2e}")
        # Freedman–Lane with our own permutations: permute the reduced model's residuals.
        Hr = Xr @ np.linalg.pinv(Xr)
        E = Y - Hr @ Y
        fits = Hr @ Y

        def fstat(Ys):
            Hf = X @ np.linalg.pinv(X)
            sse_f = ((Ys - Hf @ Ys) ** 2).sum(0)
            sse_r = ((Ys - Hr @ Ys) ** 2).sum(0)
            return ((sse_r - sse_f) / len(cols)) / (sse_f / (n - X.shape[1]))

        f0 = fstat(Y)
        cnt = np.zeros(m)
        mx = []
        for _ in range(perms):
            fp = fstat(E[rng.permutation(n)] + fits)
            cnt += fp >= f0 * (1 - 1e-12)
            mx.append(fp.max())
        p = (1 + cnt) / (1 + perms)
        fwe = (1 + (np.array(mx)[None, :] >= f0[:, None] * (1 - 1e-12)).sum(1)) / (1 + perms)
        ok1, z1 = mc_ok(r["p"], p, perms, perms)
        ok2, z2 = mc_ok(r["p_fwe"], fwe, perms, perms)
        report(f"linear model {term}: Freedman–Lane p and p_fwe within Monte Carlo error", ok1 and ok2,
               f"max |z| {z1:.2f}, {z2:.2f}")


def check_adonis():
    rng = np.random.default_rng(4)
    n = 18
    age = rng.uniform(0, 1, n)
    grp = np.array(["a"] * 9 + ["b"] * 9)
    x = np.c_[3 * age + 0.3 * rng.standard_normal(n), 0.3 * rng.standard_normal(n), (grp == "b") * 0.2]
    D = np.linalg.norm(x[:, None] - x[None], axis=2)
    design = {"group": grp, "age": age}
    X, spans = design_matrix(design)
    A = -0.5 * D**2
    J = np.eye(n) - 1.0 / n
    G = J @ A @ J
    H = lambda M: M @ np.linalg.pinv(M)  # noqa: E731
    Hf = H(X)
    ss_res = np.trace((np.eye(n) - Hf) @ G)
    df_res = n - np.linalg.matrix_rank(X)
    perms = 1999
    for by in ("sequential", "marginal"):
        r = ss.adonis(D, design, by=by, permutations=perms, seed=3)
        names = list(spans)
        for k, name in enumerate(names):
            others = names[:k] if by == "sequential" else [o for o in names if o != name]
            zc = [0] + sum((spans[o] for o in others), [])
            Z = X[:, zc]
            XZ = X[:, zc + spans[name]]
            ssx = np.trace((H(XZ) - H(Z)) @ G)
            f = (ssx / len(spans[name])) / (ss_res / df_res)
            t = r["terms"][k]
            good = abs(t["ss"] - ssx) <= 1e-10 * np.trace(G) and abs(t["f"] - f) <= 1e-10 * max(f, 1)
            good = good and abs(t["r_squared"] - ssx / np.trace(G)) < 1e-10
            report(f"adonis {by} {name}: SS, F, R²", good, f"SS {t['ss']:.6g} vs {ssx:.6g}, F {t['f']:.6g} vs {f:.6g}")
            # Our own permutations of the reduced model's residual matrix.
            Rz = np.eye(n) - H(Z)
            Gz = Rz @ G @ Rz
            Hx = H(XZ) - H(Z)
            hits = 0
            for _ in range(perms):
                pi = rng.permutation(n)
                Gp = Gz[np.ix_(pi, pi)]
                fp = (np.trace(Hx @ Gp) / len(spans[name])) / (np.trace((np.eye(n) - Hf) @ Gp) / df_res)
                hits += fp >= f * (1 - 1e-12)
            p = (1 + hits) / (1 + perms)
            ok, z = mc_ok([t["p_value"]], [p], perms, perms)
            report(f"adonis {by} {name}: p within Monte Carlo error", ok, f"{t['p_value']:.4f} vs {p:.4f} (|z| {z:.2f})")


def check_quality():
    rng = np.random.default_rng(5)
    n, nv = 9, 60
    base = rng.standard_normal((nv, 3))
    modes = rng.standard_normal((4, nv, 3))
    pts = [base + np.tensordot(rng.standard_normal(4) * [2, 1, 0.5, 0.2], modes, 1) + 0.01 * rng.standard_normal((nv, 3)) for _ in range(n)]
    r = ss.model_quality(pts, samples=4000, seed=1)
    X = np.array(pts).reshape(n, -1)
    Xc = X - X.mean(0)
    lam = np.linalg.svd(Xc, compute_uv=False) ** 2 / (n - 1)
    lam = lam[: n - 1]
    comp = np.cumsum(lam) / lam.sum()
    report("compactness vs numpy SVD", rel(r["compactness"], comp) < 1e-10, f"max rel {rel(r['compactness'], comp):.2e}")
    report("eigenvalues vs numpy SVD", rel(r["eigenvalues"], lam) < 1e-10, f"max rel {rel(r['eigenvalues'], lam):.2e}")
    gen = np.zeros((n - 2, n))
    for i in range(n):
        O = np.delete(X, i, 0)
        mo = O.mean(0)
        _, _, Vt = np.linalg.svd(O - mo, full_matrices=False)
        rv = X[i] - mo
        for m in range(1, n - 1):
            E = Vt[:m]
            res = rv - E.T @ (E @ rv)
            gen[m - 1, i] = np.sqrt((res**2).sum() / nv)
    g = gen.mean(1)
    report("generalization vs explicit leave-one-out PCA", rel(r["generalization"], g) < 1e-10, f"max rel {rel(r['generalization'], g):.2e}")
    _, _, Vt = np.linalg.svd(Xc, full_matrices=False)
    spec = []
    for m in range(1, len(lam) + 1):
        b = rng.standard_normal((4000, m)) * np.sqrt(lam[:m])
        Ys = X.mean(0) + b @ Vt[:m]
        dmin = np.sqrt(((Ys[:, None, :] - X[None]) ** 2).sum(2) / nv).min(1)
        spec.append((dmin.mean(), dmin.std(ddof=1) / np.sqrt(len(dmin))))
    z = max(abs(a - s) / np.hypot(se, se2) for a, se2, (s, se) in zip(r["specificity"], r["specificity_se"], spec))
    report("specificity within Monte Carlo error", z < 4.5, f"max |z| {z:.2f}")


def main():
    check_vertex()
    check_local_frames()
    check_linear_model()
    check_adonis()
    check_quality()
    if FAILS:
        print(f"vertex_reference: {len(FAILS)} FAIL")
        sys.exit(1)
    print("vertex_reference: all checks passed")


if __name__ == "__main__":
    main()
