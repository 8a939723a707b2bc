#!/usr/bin/env python3
"""Reference implementation (numpy + scipy only) of the two elastic shape metrics of
docs/elastic.md, written from that page and the papers it cites:

* the square-root normal field (SRNF) and its rotation-reduced L2 distance: Jermyn, Kurtek,
  Klassen & Srivastava, "Elastic shape matching of parameterized surfaces using square root
  normal fields", ECCV 2012;
* the six-coefficient second-order Sobolev (H2) elastic metric and the discrete path energy:
  Su, Bauer, Preston, Laga & Klassen, "Shape analysis of surfaces using general elastic
  metrics", JMIV 2020; Hartman, Sukurdeep, Klassen, Charon & Bauer, "Elastic shape analysis of
  surfaces with second-order Sobolev metrics: a comprehensive numerical framework", IJCV 2023.

Usage (from the repository root):
    validation/.venv/bin/python validation/elastic_reference.py --self-test

Everything is float64 and vectorized over faces (no Python loop over faces or vertices). The
first-order terms are computed "the matrix way" (g, g^-1, B, A = g^-1 B, its symmetric and
antisymmetric parts, w = nu^T H, traces with einsum), not with the scalar closed forms that
docs/elastic.md gives as simplifications; the self-test checks those closed forms against the
matrix forms and against the norms taken from the definition <X, Y> = tr(X* Y), X* = g^-1 X^T g.

Shapes are (#V, 3) vertex arrays, F the (#F, 3) integer faces (i, j, k) oriented outward, a
tangent vector h a (#V, 3) array of vertex velocities, a path a (T, #V, 3) array. Coefficients
are (a0, a1, b1, c1, d1, a2) or a preset name of PRESETS.
"""

import argparse
import sys

import numpy as np
import scipy.sparse as sp

PRESETS = {
    "stretch": (1.0, 1.0, 10.0, 0.1, 0.0, 0.0),
    "second-order": (1.0, 10.0, 10.0, 0.01, 0.0, 1.0),
    "bend": (0.01, 1.0, 1.0, 10.0, 1.0, 1.0),
    "first-order": (1.0, 1.0, 1.0, 0.1, 0.0, 0.0),
    "h1": (1.0, 1.0, 1.0, 1.0, 1.0, 0.0),
}

TERM_NAMES = ("l2", "shear", "stretch", "normal", "rotation", "laplacian")


# ----------------------------------------------------------------------------- input checks


def _points(V, name="V"):
    V = np.asarray(V, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"{name} must be (#V, 3), got {V.shape}")
    return V


def _faces(F, nv=None):
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] != 3 or not np.issubdtype(F.dtype, np.integer):
        raise ValueError(f"F must be an integer (#F, 3) array, got {F.dtype} {F.shape}")
    if nv is not None and F.size and (F.min() < 0 or F.max() >= nv):
        raise ValueError("F refers to a vertex outside V")
    return F.astype(np.int64)


def coefficients(coeffs):
    """(a0, a1, b1, c1, d1, a2) as a float64 array of 6 non-negative numbers, from a preset name
    of PRESETS or a 6-sequence."""
    if isinstance(coeffs, str):
        if coeffs not in PRESETS:
            raise ValueError(f"unknown preset {coeffs!r}; presets: {', '.join(PRESETS)}")
        coeffs = PRESETS[coeffs]
    c = np.asarray(coeffs, dtype=np.float64).ravel()
    if c.shape != (6,) or not np.all(np.isfinite(c)) or np.any(c < 0):
        raise ValueError(f"coefficients must be 6 finite numbers >= 0, got {coeffs!r}")
    return c


# ----------------------------------------------------------------------------- face geometry


def face_geometry(q, F):
    """Per-face quantities of a shape q on faces F (i, j, k):

    e1 = q_j - q_i, e2 = q_k - q_i, E = [e1 e2] (#F, 3, 2), the Gram matrix g = E^T E
    (#F, 2, 2; the first fundamental form in the face's barycentric coordinates),
    c = e1 x e2, D = |e1 x e2|^2 (= det g by Lagrange's identity; computed from the cross
    product, which does not cancel), a_f = sqrt(D)/2 and nu_f = c/sqrt(D).
    Returns a dict with keys E, g, cross, D, area, nu (nu is nan for a zero-area face).
    """
    q = _points(q, "q")
    F = _faces(F, len(q))
    qi, qj, qk = q[F[:, 0]], q[F[:, 1]], q[F[:, 2]]
    e1 = qj - qi
    e2 = qk - qi
    E = np.stack([e1, e2], axis=2)
    g = np.einsum("fir,fis->frs", E, E)
    cr = np.cross(e1, e2)
    D = np.einsum("fi,fi->f", cr, cr)
    sq = np.sqrt(D)
    with np.errstate(invalid="ignore", divide="ignore"):
        nu = cr / sq[:, None]
    return {"E": E, "g": g, "cross": cr, "D": D, "area": 0.5 * sq, "nu": nu}


def face_areas(q, F):
    """a_f = |e1 x e2| / 2 per face."""
    q = _points(q, "q")
    F = _faces(F, len(q))
    cr = np.cross(q[F[:, 1]] - q[F[:, 0]], q[F[:, 2]] - q[F[:, 0]])
    return 0.5 * np.sqrt(np.einsum("fi,fi->f", cr, cr))


def vertex_areas(q, F):
    """Lumped (barycentric) vertex area m_v = sum_{f containing v} a_f / 3, shape (#V,)."""
    q = _points(q, "q")
    F = _faces(F, len(q))
    a = face_areas(q, F)
    return np.bincount(F.ravel(), weights=np.repeat(a / 3.0, 3), minlength=len(q))


def face_cotangents(q, F):
    """Per face the cotangents of its angles at i, j, k (#F, 3), from dot and cross products only:
    cot at k = ((q_i - q_k) . (q_j - q_k)) / sqrt(D), and likewise at i and j, with
    sqrt(D) = |e1 x e2| (twice the face area, the same for the three corners)."""
    q = _points(q, "q")
    F = _faces(F, len(q))
    qi, qj, qk = q[F[:, 0]], q[F[:, 1]], q[F[:, 2]]
    cr = np.cross(qj - qi, qk - qi)
    sq = np.sqrt(np.einsum("fi,fi->f", cr, cr))
    dot_i = np.einsum("fx,fx->f", qj - qi, qk - qi)
    dot_j = np.einsum("fx,fx->f", qk - qj, qi - qj)
    dot_k = np.einsum("fx,fx->f", qi - qk, qj - qk)
    return np.stack([dot_i, dot_j, dot_k], axis=1) / sq[:, None]


def cotangent_laplacian(q, F):
    """The cotangent Laplacian L as a scipy.sparse CSR matrix (#V, #V):

        (L h)_v = 1/2 sum_{u ~ v} (cot alpha_uv + cot beta_uv) (h_u - h_v),

    alpha_uv, beta_uv the angles opposite the edge uv in its two faces; so L = W - diag(W 1) with
    W_uv = 1/2 sum of the cotangents opposite uv. (L h)_v / m_v is the mean-value Laplace-Beltrami
    operator at v. K = -L is the cotangent stiffness matrix: sum_f a_f |grad h|^2 = h^T K h for a
    piecewise-linear scalar h."""
    q = _points(q, "q")
    F = _faces(F, len(q))
    n = len(q)
    cot = face_cotangents(q, F)
    i, j, k = F[:, 0], F[:, 1], F[:, 2]
    # edge (j, k) is opposite i, (k, i) opposite j, (i, j) opposite k
    rows = np.concatenate([j, k, k, i, i, j])
    cols = np.concatenate([k, j, i, k, j, i])
    w = 0.5 * np.concatenate([cot[:, 0], cot[:, 0], cot[:, 1], cot[:, 1], cot[:, 2], cot[:, 2]])
    W = sp.coo_matrix((w, (rows, cols)), shape=(n, n)).tocsr()
    deg = np.asarray(W.sum(axis=1)).ravel()
    return (W - sp.diags(deg)).tocsr()


def cotangent_stiffness(q, F):
    """K = -L, symmetric positive semi-definite (for a Delaunay-like mesh), h^T K h =
    1/2 sum_edges (cot alpha + cot beta) (h_u - h_v)^2, the Dirichlet energy of a scalar h."""
    return (-cotangent_laplacian(q, F)).tocsr()


# ----------------------------------------------------------------------------- SRNF


def srnf(V, F):
    """Square-root normal field, one vector per face (#F, 3) (Jermyn et al. ECCV 2012):

        n_f = 1/2 (e1 x e2),    q_f = n_f / sqrt(|n_f|)    (0 for a face of zero area),

    so |q_f|^2 = |n_f| = a_f and sum_f |q_f|^2 is the surface's area."""
    V = _points(V)
    F = _faces(F, len(V))
    n = 0.5 * np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    norm = np.sqrt(np.einsum("fi,fi->f", n, n))
    out = np.zeros_like(n)
    pos = norm > 0
    out[pos] = n[pos] / np.sqrt(norm[pos])[:, None]
    return out


def srnf_align(A, B, F, group="so3"):
    """SRNF distance and the optimal rotation: (d, R) with d = min_R ||q_A - R q_B||.

    Both shapes are first scaled to unit total area (shape / sqrt(area); the SRNF of s q is s q,
    translation does not change it), so ||q_A|| = ||q_B|| = 1 with ||x||^2 = sum_f |x_f|^2. R is
    the orthogonal Procrustes fit of M = sum_f q_A,f q_B,f^T: SVD M = U S V^T, R = U V^T, with the
    last column of U (the smallest singular value) negated when det(U V^T) < 0 and the group is
    SO(3) ("so3"); "o3" allows reflections. With c = tr(R^T M) (clamped to [-1, 1] against
    rounding), d = sqrt(2 - 2c), computed as 2 sin(rho/2), rho = atan2(sqrt(1 - c^2), c); d lies
    in [0, 2]. R acts on q_B: the residual is q_A - q_B R^T in row-vector form."""
    group = group.lower()
    if group not in ("so3", "o3"):
        raise ValueError(f"group must be 'so3' or 'o3', got {group!r}")
    A = _points(A, "A")
    B = _points(B, "B")
    if A.shape != B.shape:
        raise ValueError(f"A and B must have the same shape, got {A.shape} and {B.shape}")
    F = _faces(F, len(A))
    qa = srnf(A, F)
    qb = srnf(B, F)
    area_a = float(np.sum(qa * qa))
    area_b = float(np.sum(qb * qb))
    if not (area_a > 0 and area_b > 0):
        raise ValueError("a shape of zero area has no SRNF distance")
    qa = srnf(A / np.sqrt(area_a), F)
    qb = srnf(B / np.sqrt(area_b), F)
    M = qa.T @ qb
    U, S, Vt = np.linalg.svd(M)
    if group == "so3" and np.linalg.det(U @ Vt) < 0:
        U = U.copy()
        U[:, -1] *= -1
    R = U @ Vt
    c = float(np.clip(np.trace(R.T @ M), -1.0, 1.0))
    rho = np.arctan2(np.sqrt(1.0 - c * c), c)
    return float(2.0 * np.sin(rho / 2.0)), R


def srnf_distance(A, B, F, group="so3"):
    """d(A, B) = min_{R in SO(3) or O(3)} ||q_A - R q_B|| after scaling both to unit area; see
    srnf_align."""
    return srnf_align(A, B, F, group)[0]


# ----------------------------------------------------------------------------- SRNF modulo reparametrization


def tangent_fields(degree, P):
    """The unit tangent fields of spherical-harmonic degree 1..L at the unit points P (#N, 3):
    (#N, 2L(L+2), 3), in pairs (grad Y / sqrt(l(l+1)), p x grad Y / sqrt(l(l+1))) per real
    harmonic Y, harmonics ordered by l, then m = 0, 1, -1, 2, -2, ... (docs/elastic.md).

    Y_l^m = N_lm Q_l^m(z) Re (x + iy)^m, Y_l^-m = N_lm Q_l^m(z) Im (x + iy)^m, Q_l^m the m-th
    derivative of the Legendre polynomial P_l, N_lm = sqrt((2l+1)/(4 pi) (l-m)!/(l+m)!) times
    sqrt(2) for m > 0 (orthonormal real harmonics without the Condon-Shortley sign). They are
    polynomials in (x, y, z): the surface gradient is the tangent projection of the Euclidean
    gradient, d/dx (x+iy)^m = m (x+iy)^(m-1), d/dy = i m (x+iy)^(m-1), d/dz Q_l^m = Q_l^(m+1)."""
    from math import factorial
    from numpy.polynomial import legendre as leg

    P = np.asarray(P, dtype=np.float64)
    x, y, z = P[:, 0], P[:, 1], P[:, 2]
    w = x + 1j * y
    out = []
    for l in range(1, degree + 1):
        Pl = np.zeros(l + 1)
        Pl[l] = 1.0
        for m in range(0, l + 1):
            Q = leg.legval(z, leg.legder(Pl, m)) if m <= l else 0 * z
            dQ = leg.legval(z, leg.legder(Pl, m + 1)) if m + 1 <= l else 0 * z
            N = np.sqrt((2 * l + 1) / (4 * np.pi) * factorial(l - m) / factorial(l + m))
            if m > 0:
                N *= np.sqrt(2.0)
            wm = w**m
            dwm = m * w ** (m - 1) if m > 0 else 0 * w
            # Euclidean gradients of N Q(z) Re/Im w^m.
            grads = []
            for part in (np.real, np.imag) if m > 0 else (np.real,):
                gx = N * Q * part(dwm)
                gy = N * Q * part(1j * dwm)
                gz = N * dQ * part(wm)
                grads.append(np.stack([gx, gy, gz], axis=1))
            for G in grads:
                t = G - np.einsum("ni,ni->n", G, P)[:, None] * P
                t /= np.sqrt(l * (l + 1))
                out.append(t)
                out.append(np.cross(P, t))
    return np.stack(out, axis=1)


def field_degrees(degree):
    """The degree l of every tangent field of tangent_fields, in its order."""
    return np.array([l for l in range(1, degree + 1) for _ in range(2 * (2 * l + 1))])


def locate_brute(S, FB, P):
    """For every unit point of P, the first spherical triangle (a, b, c) of the sphere map S
    (faces FB) with det[a, b, p], det[b, c, p], det[c, a, p] all >= 0 (brute force over the
    faces), or -1."""
    a, b, c = S[FB[:, 0]], S[FB[:, 1]], S[FB[:, 2]]
    s0 = np.einsum("fi,ni->nf", np.cross(b, c), P)
    s1 = np.einsum("fi,ni->nf", np.cross(c, a), P)
    s2 = np.einsum("fi,ni->nf", np.cross(a, b), P)
    ok = (s0 >= 0) & (s1 >= 0) & (s2 >= 0)
    return np.where(ok.any(axis=1), ok.argmax(axis=1), -1)


# The free-form step's area barrier (docs/elastic.md): beta * ln^2(r_f / tau) for every face of
# F whose area ratio r_f (flat area of the displaced points over that of the base points, along
# the face's direction) lies in (0, tau).
BARRIER_RATIO = 0.25
BARRIER_WEIGHT = 1e-4


def area_barrier(F, base, X, beta=BARRIER_WEIGHT, tau=BARRIER_RATIO):
    """Value of the area barrier at the displaced points X (#N, 3) over the base points base
    (#N, 3) on faces F, and its gradient in X (#N, 3)."""
    Fa, Fb, Fc = F[:, 0], F[:, 1], F[:, 2]
    nf = base[Fa] + base[Fb] + base[Fc]
    nf = nf / np.linalg.norm(nf, axis=1)[:, None]

    def area2(P):
        return np.einsum("fi,fi->f", nf, np.cross(P[Fb] - P[Fa], P[Fc] - P[Fa]))

    r = area2(X) / area2(base)
    on = (r > 0.0) & (r < tau)
    t = np.log(np.where(on, r, tau) / tau)
    value = beta * float(np.sum(t * t))
    # d beta t^2 / d(2A) = 2 beta t / (2A); d(2A)/dX_a = n x (X_c - X_b), cyclically.
    w = np.where(on, 2.0 * beta * t / np.where(on, area2(X), 1.0), 0.0)[:, None]
    G = np.zeros_like(X)
    np.add.at(G, Fa, w * np.cross(nf, X[Fc] - X[Fb]))
    np.add.at(G, Fb, w * np.cross(nf, X[Fa] - X[Fc]))
    np.add.at(G, Fc, w * np.cross(nf, X[Fb] - X[Fa]))
    return value, G


def reparam_objective(A, F, BV, BF, BS, base, degree, lam, c, group="so3", located=None):
    """Objective and gradient of one warp step of the SRNF reparametrization (docs/elastic.md):

        p_v = normalize(u_v + sum_j c_j e_j(u_v)),   x_v = B(p_v) (B interpolated in its
        spherical triangle by central-projection barycentric coordinates lambda_i = w_i / s,
        w_i = r_i . p, r = (b x c, c x a, a x b)),
        E(c) = 2 - 2 tr(O^T M) / (|q_A| |q_x|) + lam sum_j l_j (l_j + 1) c_j^2,

    (free-form steps, degree 0: lam times the Dirichlet sum over F's edges instead of the
    spectral penalty, plus the area barrier of the displaced points u_v + d_v),

    M = sum_f q_A,f q_x,f^T over F, O its orthogonal Procrustes fit. A (#N, 3) on F; B's surface
    BV (#VB, 3), faces BF, sphere map BS (#VB, 3); base (#N, 3) the unit points u_v. Returns
    (E, dE/dc); the gradient by the chain rule written out (envelope theorem for O). `located`
    may give B's face of every p (else brute force)."""
    A, BV, BS, base = (np.asarray(t, dtype=np.float64) for t in (A, BV, BS, base))
    F, BF = np.asarray(F, dtype=np.int64), np.asarray(BF, dtype=np.int64)
    c = np.asarray(c, dtype=np.float64)
    if degree == 0:
        # Free-form step: every point moves by its own tangent vector d_v (c = d flattened),
        # with the Dirichlet term lam * sum over F's edges of |d_i - d_j|^2.
        D = c.reshape(-1, 3)
        D = D - np.einsum("ni,ni->n", D, base)[:, None] * base
        wt = base + D
    else:
        E = tangent_fields(degree, base)  # (N, nb, 3)
        wt = base + np.einsum("j,nji->ni", c, E)
    ln = np.linalg.norm(wt, axis=1)
    p = wt / ln[:, None]
    face = locate_brute(BS, BF, p) if located is None else np.asarray(located)
    if np.any(face < 0):
        raise ValueError("a point lies in no spherical triangle of B")
    T = BF[face]
    a, b, cc = BS[T[:, 0]], BS[T[:, 1]], BS[T[:, 2]]
    r = np.stack([np.cross(b, cc), np.cross(cc, a), np.cross(a, b)], axis=1)  # (N, 3, 3)
    wts = np.einsum("nki,ni->nk", r, p)
    s = wts.sum(axis=1)
    lamb = wts / s[:, None]
    PB = BV[T]  # (N, 3 corners, 3)
    x = np.einsum("nk,nki->ni", lamb, PB)
    qa = srnf(A, F)
    n = 0.5 * np.cross(x[F[:, 1]] - x[F[:, 0]], x[F[:, 2]] - x[F[:, 0]])
    nl = np.linalg.norm(n, axis=1)
    q = n / np.sqrt(nl)[:, None]
    M = qa.T @ q
    sigma = np.linalg.norm(qa) * np.linalg.norm(q)
    U, S, Vt = np.linalg.svd(M / sigma)
    if group == "so3" and np.linalg.det(U @ Vt) < 0:
        U = U.copy()
        U[:, -1] *= -1
    O = U @ Vt
    ct = float(np.trace(O.T @ M) / sigma)
    if degree == 0:
        ed = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
        ed = np.unique(ed, axis=0)
        C3 = c.reshape(-1, 3)
        diff = C3[ed[:, 0]] - C3[ed[:, 1]]
        barrier, gbar = area_barrier(F, base, wt)
        value = 2.0 - 2.0 * ct + lam * float(np.sum(diff * diff)) + barrier
    else:
        pen = lam * field_degrees(degree) * (field_degrees(degree) + 1)
        value = 2.0 - 2.0 * ct + float(np.sum(pen * c * c))
    # dE/dq, then dq/dn = (I - n n^T / 2 |n|^2) / sqrt|n|, then dn/dx.
    gq = -2.0 * (qa @ O / sigma - ct * q / np.sum(q * q))
    nh = n / nl[:, None]
    gn = (gq - 0.5 * np.einsum("fi,fi->f", nh, gq)[:, None] * nh) / np.sqrt(nl)[:, None]
    e1 = x[F[:, 1]] - x[F[:, 0]]
    e2 = x[F[:, 2]] - x[F[:, 0]]
    gj = 0.5 * np.cross(e2, gn)
    gk = 0.5 * np.cross(gn, e1)
    gx = np.zeros_like(x)
    np.add.at(gx, F[:, 1], gj)
    np.add.at(gx, F[:, 2], gk)
    np.add.at(gx, F[:, 0], -(gj + gk))
    # dx/dp = sum_k P_k (r_k - lambda_k sum r)^T / s.
    rr = r.sum(axis=1)
    pg = np.einsum("nki,ni->nk", PB, gx)
    gp = (np.einsum("nk,nki->ni", pg, r) - np.einsum("nk,nk->n", pg, lamb)[:, None] * rr) / s[:, None]
    gu = (gp - np.einsum("ni,ni->n", p, gp)[:, None] * p) / ln[:, None]
    if degree == 0:
        gu = gu + gbar
        G = gu - np.einsum("ni,ni->n", gu, base)[:, None] * base
        np.add.at(G, ed[:, 0], 2.0 * lam * diff)
        np.add.at(G, ed[:, 1], -2.0 * lam * diff)
        return value, G.ravel()
    grad = np.einsum("nji,ni->j", E, gu) + 2.0 * pen * c
    return value, grad


# ----------------------------------------------------------------------------- H2 metric


def _gnorm2(X, g, ginv):
    """|X|^2 = tr(X* X), X* = g^-1 X^T g: the norm of a (1,1)-tensor X (#F, 2, 2) in metric g."""
    Xstar = ginv @ np.swapaxes(X, 1, 2) @ g
    return np.einsum("frs,fsr->f", Xstar, X)


def first_order_face_terms(q, h, F, definitions=False):
    """Per-face first-order quantities (#F,) of the tangent vector h at the shape q.

    With H = [d1 d2], d1 = h_j - h_i, d2 = h_k - h_i (3 x 2, dh = H), E = [e1 e2] (dq = E),
    g = E^T E, B = E^T H (B_rs = e_r . d_s), A = g^-1 B (dh_par = E A, E g^-1 E^T being the
    projector onto the face's plane), S = tr A, B_s = (B + B^T)/2, B_a = (B - B^T)/2,
    w = nu^T H = (nu . d1, nu . d2):

        stretch  |A_+|^2  = S^2 / 2
        shear    |A_m|^2  = tr((g^-1 B_s)^2) - S^2/2
        rotation |A_0|^2  = -tr((g^-1 B_a)^2)
        normal   |A_perp|^2 = w g^-1 w^T
        total    tr(g^-1 H^T H)   (the squared norm of dh in g; the four above add up to it)

    all evaluated as matrix expressions with einsum. Also returned: area (a_f).

    With definitions=True, also: the norms taken from the definition
    <X, Y> = tr(X* Y), X* = g^-1 X^T g, of the parts A_+ = (S/2) I, A_m = g^-1 B_s - A_+,
    A_0 = g^-1 B_a and dh_perp = nu nu^T H ("def_*"); the closed forms of docs/elastic.md
    S^2/2 - 2 det(B_s)/D and 2 beta^2/D, beta = (B_12 - B_21)/2 ("closed_*"); det g ("det_g")
    next to D; and the largest |E A + nu w - H| per face ("split_residual"), the check that
    dh = dh_par + dh_perp.
    """
    q = _points(q, "q")
    h = _points(h, "h")
    if h.shape != q.shape:
        raise ValueError(f"h must have the shape of q {q.shape}, got {h.shape}")
    F = _faces(F, len(q))
    geo = face_geometry(q, F)
    if np.any(geo["D"] <= 0):
        raise ValueError("the H2 metric needs every face to have a positive area")
    E, g, D, nu = geo["E"], geo["g"], geo["D"], geo["nu"]
    hi, hj, hk = h[F[:, 0]], h[F[:, 1]], h[F[:, 2]]
    H = np.stack([hj - hi, hk - hi], axis=2)
    ginv = np.linalg.inv(g)
    B = np.einsum("fir,fis->frs", E, H)
    A = ginv @ B
    S = np.einsum("frr->f", A)
    Bt = np.swapaxes(B, 1, 2)
    Bs = 0.5 * (B + Bt)
    Ba = 0.5 * (B - Bt)
    GBs = ginv @ Bs
    GBa = ginv @ Ba
    w = np.einsum("fi,fis->fs", nu, H)
    out = {
        "area": geo["area"],
        "stretch": 0.5 * S * S,
        "shear": np.einsum("frs,fsr->f", GBs, GBs) - 0.5 * S * S,
        "rotation": -np.einsum("frs,fsr->f", GBa, GBa),
        "normal": np.einsum("fr,frs,fs->f", w, ginv, w),
        "total": np.einsum("frs,fis,fir->f", ginv, H, H),
    }
    if definitions:
        eye = np.broadcast_to(np.eye(2), A.shape)
        Aplus = 0.5 * S[:, None, None] * eye
        Am = GBs - Aplus
        A0 = GBa
        Hperp = nu[:, :, None] * w[:, None, :]
        out["def_stretch"] = _gnorm2(Aplus, g, ginv)
        out["def_shear"] = _gnorm2(Am, g, ginv)
        out["def_rotation"] = _gnorm2(A0, g, ginv)
        out["def_normal"] = np.einsum("frs,fis,fir->f", ginv, Hperp, Hperp)
        out["def_tangential"] = _gnorm2(A, g, ginv)
        out["decomposition_residual"] = np.abs(Aplus + Am + A0 - A).max(axis=(1, 2))
        out["closed_shear"] = 0.5 * S * S - 2.0 * np.linalg.det(Bs) / D
        beta = 0.5 * (B[:, 0, 1] - B[:, 1, 0])
        out["closed_rotation"] = 2.0 * beta * beta / D
        out["det_g"] = np.linalg.det(g)
        out["D"] = D
        out["split_residual"] = np.abs(E @ A + Hperp - H).max(axis=(1, 2))
    return out


def h2_terms(q, h, F):
    """The six terms of G_q(h, h), unweighted, as a dict (keys TERM_NAMES):

        l2        = sum_v m_v |h_v|^2                 (m_v the lumped vertex area)
        shear     = sum_f a_f |A_m|^2
        stretch   = sum_f a_f |A_+|^2
        normal    = sum_f a_f |A_perp|^2
        rotation  = sum_f a_f |A_0|^2
        laplacian = sum_v |(L h)_v|^2 / m_v           (L the cotangent Laplacian)

    so G_q(h, h) = a0 l2 + a1 shear + b1 stretch + c1 normal + d1 rotation + a2 laplacian.
    See first_order_face_terms and cotangent_laplacian for the per-face quantities."""
    q = _points(q, "q")
    h = _points(h, "h")
    F = _faces(F, len(q))
    fo = first_order_face_terms(q, h, F)
    a = fo["area"]
    m = vertex_areas(q, F)
    Lh = cotangent_laplacian(q, F) @ h
    return {
        "l2": float(np.einsum("v,vi,vi->", m, h, h)),
        "shear": float(a @ fo["shear"]),
        "stretch": float(a @ fo["stretch"]),
        "normal": float(a @ fo["normal"]),
        "rotation": float(a @ fo["rotation"]),
        "laplacian": float(np.sum(np.einsum("vi,vi->v", Lh, Lh) / m)),
    }


def h2_norm2(q, h, F, coeffs="stretch"):
    """G_q(h, h) of the six-coefficient H2 metric (Su et al. JMIV 2020; Hartman et al. IJCV 2023),
    coefficients (a0, a1, b1, c1, d1, a2) or a preset name:

        G_q(h, h) = a0 sum_v m_v |h_v|^2
                  + sum_f a_f (a1 |A_m|^2 + b1 |A_+|^2 + c1 |A_perp|^2 + d1 |A_0|^2)
                  + a2 sum_v |(L h)_v|^2 / m_v."""
    c = coefficients(coeffs)
    t = h2_terms(q, h, F)
    return float(sum(ci * t[name] for ci, name in zip(c, TERM_NAMES)))


def path_energy(path, F, coeffs="stretch"):
    """Discrete path energy of T >= 2 shapes q_0..q_{T-1} at times i/(T-1):

        E = (T - 1) sum_{i=0}^{T-2} G_{(q_i + q_{i+1})/2}(q_{i+1} - q_i, q_{i+1} - q_i),

    the midpoint Riemann sum of int_0^1 G_{q(t)}(q', q') dt; symmetric under reversal."""
    path = np.asarray(path, dtype=np.float64)
    if path.ndim != 3 or path.shape[2] != 3 or path.shape[0] < 2:
        raise ValueError(f"path must be (T >= 2, #V, 3), got {path.shape}")
    c = coefficients(coeffs)
    T = path.shape[0]
    total = 0.0
    for i in range(T - 1):  # a loop over the T - 1 steps only
        total += h2_norm2(0.5 * (path[i] + path[i + 1]), path[i + 1] - path[i], F, c)
    return float((T - 1) * total)


# ----------------------------------------------------------------------------- test meshes


def icosahedron():
    """The 12 vertices (0, +-1, +-phi) and cyclic permutations, normalized, and its 20 faces
    oriented outward."""
    p = (1.0 + np.sqrt(5.0)) / 2.0
    V = np.array([[-1, p, 0], [1, p, 0], [-1, -p, 0], [1, -p, 0],
                  [0, -1, p], [0, 1, p], [0, -1, -p], [0, 1, -p],
                  [p, 0, -1], [p, 0, 1], [-p, 0, -1], [-p, 0, 1]], dtype=np.float64)
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    F = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
                  [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
                  [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
                  [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    return V, _orient_outward(V, F)


def _orient_outward(V, F):
    c = V[F].mean(axis=1)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    flip = np.einsum("fi,fi->f", n, c) < 0
    F = F.copy()
    F[flip] = F[flip][:, ::-1]
    return F


def icosphere(level):
    """Icosahedron, then `level` midpoint subdivisions (each face into 4, edge midpoints shared),
    projected to the unit sphere; faces oriented outward. 10 4^level + 2 vertices."""
    V, F = icosahedron()
    for _ in range(level):
        nv = len(V)
        edges = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
        edges.sort(axis=1)
        uniq, inv = np.unique(edges, axis=0, return_inverse=True)
        inv = inv.ravel()
        mid = V[uniq].mean(axis=1)
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        nf = len(F)
        ab, bc, ca = nv + inv[:nf], nv + inv[nf:2 * nf], nv + inv[2 * nf:]
        a, b, c = F[:, 0], F[:, 1], F[:, 2]
        F = np.concatenate([np.stack([a, ab, ca], 1), np.stack([b, bc, ab], 1),
                            np.stack([c, ca, bc], 1), np.stack([ab, bc, ca], 1)])
        V = np.concatenate([V, mid])
    return V, F


def smooth_deformation(V, rng=None, amp=0.15):
    """A smooth genus-zero shape from unit-sphere points V: radial bumps r = 1 + sum of low-degree
    polynomials in (x, y, z) (spherical-harmonic-like, degrees 1-3), then an anisotropic stretch
    and a shear. amp sets the bump size; rng=None gives a fixed shape."""
    x, y, z = V[:, 0], V[:, 1], V[:, 2]
    feats = np.stack([x, y, z, x * y, y * z, z * x, x * x - y * y, 3 * z * z - 1,
                      x * (x * x - 3 * y * y), z * (5 * z * z - 3), x * y * z], axis=1)
    if rng is None:
        w = np.array([0.3, -0.2, 0.25, 0.5, -0.4, 0.3, 0.35, 0.2, -0.3, 0.25, 0.4])
        stretch = np.array([[1.3, 0.1, 0.0], [0.0, 0.9, 0.15], [0.05, 0.0, 0.75]])
    else:
        w = rng.uniform(-1, 1, feats.shape[1]) * 0.5
        stretch = np.diag(rng.uniform(0.7, 1.4, 3)) + 0.1 * rng.uniform(-1, 1, (3, 3))
    r = 1.0 + amp * feats @ w
    return (V * r[:, None]) @ stretch.T


def smooth_field(V, rng, amp=1.0):
    """A random smooth vector field on unit-sphere points V: a random polynomial of degree <= 3 in
    the coordinates per component."""
    x, y, z = V[:, 0], V[:, 1], V[:, 2]
    feats = np.stack([np.ones_like(x), x, y, z, x * x, y * y, z * z, x * y, y * z, z * x,
                      x * x * x, y * y * y, z * z * z, x * y * z], axis=1)
    return amp * feats @ rng.standard_normal((feats.shape[1], 3)) / np.sqrt(feats.shape[1])


def random_rotation(rng, proper=True):
    """A random 3 x 3 orthogonal matrix (det +1 when proper, else -1)."""
    Q, Rr = np.linalg.qr(rng.standard_normal((3, 3)))
    Q = Q * np.sign(np.diag(Rr))
    if (np.linalg.det(Q) > 0) != proper:
        Q[:, 0] *= -1
    return Q


# ----------------------------------------------------------------------------- self-test


def _rel(a, b):
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    scale = max(float(np.max(np.abs(b))), 1e-300)
    return float(np.max(np.abs(a - b)) / scale)


def self_test():
    """Checks the reference on levels 2-3 icospheres and smooth deformations of them; prints every
    figure, returns the number of failures."""
    rng = np.random.default_rng(20261207)
    results = []

    def check(name, value, tol, kind="<="):
        ok = bool(value <= tol) if kind == "<=" else bool(value >= tol)
        results.append(ok)
        print(f"  {'ok  ' if ok else 'FAIL'} {name}: {value:.3e} ({kind} {tol:.0e})")

    meshes = []
    for level in (2, 3):
        V0, F = icosphere(level)
        meshes.append((f"sphere L{level}", V0, F))
        meshes.append((f"deformed L{level}", smooth_deformation(V0), F))

    print("mesh sanity")
    for name, V, F in meshes:
        vol = float(np.einsum("fi,fi->", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])) / 6)
        check(f"{name}: signed volume > 0 (outward faces), volume", vol, 0.0, ">=")
        check(f"{name}: min face area", float(face_areas(V, F).min()), 0.0, ">=")
        print(f"       {name}: {len(V)} vertices, {len(F)} faces, volume {vol:.6f}")

    print("f. sum_f |q_f|^2 = area")
    for name, V, F in meshes:
        q = srnf(V, F)
        check(f"{name}: |sum |q_f|^2 - area| / area",
              abs(float(np.sum(q * q)) - float(face_areas(V, F).sum())) / face_areas(V, F).sum(),
              1e-14)
        check(f"{name}: max | |q_f| - sqrt(a_f) | / max sqrt(a_f)",
              _rel(np.linalg.norm(q, axis=1), np.sqrt(face_areas(V, F))), 1e-15)
    V, F = meshes[1][1].copy(), meshes[1][2]
    V[F[0, 2]] = V[F[0, 0]]  # collapse face 0
    q = srnf(V, F)
    check("collapsed face: q_0 = 0 and finite elsewhere",
          float(np.abs(q[0]).max()) + (0.0 if np.all(np.isfinite(q)) else 1.0), 0.0)

    print("a. first-order parts (a1 = b1 = c1 = d1 = 1) = tr(g^-1 H^T H) = Dirichlet energy")
    for name, V, F in meshes:
        h = smooth_field(V / np.linalg.norm(V, axis=1, keepdims=True), rng)
        fo = first_order_face_terms(V, h, F, definitions=True)
        four = fo["shear"] + fo["stretch"] + fo["normal"] + fo["rotation"]
        check(f"{name}: per face max|sum of four - tr(g^-1 H^T H)| / max tr",
              _rel(four, fo["total"]),
              1e-12)
        K = cotangent_stiffness(V, F)
        dirichlet = float(np.einsum("vc,vc->", h, K @ h))
        t = h2_terms(V, h, F)
        four_sum = t["shear"] + t["stretch"] + t["normal"] + t["rotation"]
        check(f"{name}: |sum_f a_f (four) - sum_c h_c^T K h_c| / Dirichlet",
              abs(four_sum - dirichlet) / dirichlet, 1e-12)
        check(f"{name}: |h1 preset - l2 - Dirichlet| / h1",
              abs(h2_norm2(V, h, F, "h1") - t["l2"] - dirichlet) / h2_norm2(V, h, F, "h1"), 1e-12)
        # the spec's simplifications, against the matrix forms and the definitions
        for part in ("stretch", "shear", "rotation", "normal"):
            check(f"{name}: {part}: matrix form vs tr(X* X) definition",
                  _rel(fo[part], fo["def_" + part]), 1e-12)
        check(f"{name}: shear: S^2/2 - 2 det(B_s)/D vs matrix form",
              _rel(fo["closed_shear"], fo["shear"]), 1e-11)
        check(f"{name}: rotation: 2 beta^2/D vs matrix form",
              _rel(fo["closed_rotation"], fo["rotation"]), 1e-11)
        check(f"{name}: |A|^2 = |A_+|^2 + |A_m|^2 + |A_0|^2 (orthogonal split)",
              _rel(fo["stretch"] + fo["shear"] + fo["rotation"], fo["def_tangential"]), 1e-12)
        check(f"{name}: A = A_+ + A_m + A_0, max residual",
              float(fo["decomposition_residual"].max()),
              1e-12)
        check(f"{name}: E A + nu w = H, max residual / max|H|",
              float(fo["split_residual"].max()) / float(np.abs(h).max()), 1e-12)
        check(f"{name}: det g vs D = |e1 x e2|^2", _rel(fo["det_g"], fo["D"]), 1e-12)
        check(f"{name}: min of the four parts (all >= 0)",
              float(min(fo[p].min() for p in ("shear", "stretch", "normal", "rotation"))) /
              float(fo["total"].max()), -1e-14, ">=")

    print("b. scaling path s(t) q0, only b1 > 0: E = 2 b1 Area0 (lam - 1)^2")
    for name, V, F in meshes:
        area0 = float(face_areas(V, F).sum())
        for lam, T, b1 in ((1.7, 5, 2.5), (0.4, 2, 1.0), (3.0, 9, 0.3)):
            s = np.linspace(1.0, lam, T)
            path = s[:, None, None] * V[None]
            e = path_energy(path, F, (0, 0, b1, 0, 0, 0))
            exact = 2 * b1 * area0 * (lam - 1) ** 2
            check(f"{name}: lam={lam} T={T} b1={b1}: |E - exact| / exact (E={e:.12g})",
                  abs(e - exact) / exact, 1e-12)
            t = h2_terms(0.5 * (path[0] + path[1]), path[1] - path[0], F)
            check(f"{name}: lam={lam}: shear + normal + rotation of a scaling step / stretch",
                  (abs(t["shear"]) + abs(t["normal"]) + abs(t["rotation"])) / t["stretch"], 1e-13)

    print("c. invariance: G_{Rq}(Rh, Rh) = G_q(h, h), G_{q+c}(h, h) = G_q(h, h)")
    coeff_sets = list(PRESETS.items()) + [("random", tuple(rng.uniform(0.1, 3.0, 6)))]
    for name, V, F in meshes[2:]:
        h = smooth_field(V / np.linalg.norm(V, axis=1, keepdims=True), rng)
        R = random_rotation(rng)
        Pm = random_rotation(rng, proper=False)
        c = rng.normal(size=3) * 3
        for cname, co in coeff_sets:
            g0 = h2_norm2(V, h, F, co)
            check(f"{name} {cname}: rotation |G_Rq(Rh,Rh) - G_q(h,h)| / G",
                  abs(h2_norm2(V @ R.T, h @ R.T, F, co) - g0) / g0, 1e-12)
            check(f"{name} {cname}: reflection |G_Pq(Ph,Ph) - G_q(h,h)| / G",
                  abs(h2_norm2(V @ Pm.T, h @ Pm.T, F, co) - g0) / g0, 1e-12)
            check(f"{name} {cname}: translation |G_(q+c)(h,h) - G_q(h,h)| / G",
                  abs(h2_norm2(V + c, h, F, co) - g0) / g0, 1e-12)
            check(f"{name} {cname}: faces (j, k, i) instead of (i, j, k), |dG| / G",
                  abs(h2_norm2(V, h, np.roll(F, 1, axis=1), co) - g0) / g0, 1e-12)
        cst = np.broadcast_to(rng.normal(size=3), V.shape)
        area = float(face_areas(V, F).sum())
        t = h2_terms(V, cst, F)
        check(f"{name}: constant h: |l2 - |c|^2 Area| / l2", abs(t["l2"] - area * cst[0] @ cst[0]) /
              t["l2"], 1e-13)
        check(f"{name}: constant h: all other terms / l2",
              sum(abs(t[k]) for k in TERM_NAMES[1:]) / t["l2"], 1e-13)

    print("d. reversal: E(reversed path) = E(path)")
    for name, V, F in meshes[2:]:
        S0 = V / np.linalg.norm(V, axis=1, keepdims=True)
        A, Bsh = V, smooth_deformation(S0, rng)
        ts = np.linspace(0, 1, 4)[:, None, None]
        path = (1 - ts) * A + ts * Bsh + np.sin(np.pi * ts) * 0.2 * smooth_field(S0, rng)[None]
        for cname, co in coeff_sets:
            e = path_energy(path, F, co)
            check(f"{name} {cname}: |E(reversed) - E| / E (E={e:.9g})",
                  abs(path_energy(path[::-1], F, co) - e) / e, 1e-13)

    print("e. SRNF distance: d(A, RA) = 0, d(A, 3A) = 0, d = ||q_A - R q_B||")
    for name, V, F in meshes[2:]:
        R = random_rotation(rng)
        S0 = V / np.linalg.norm(V, axis=1, keepdims=True)
        for group in ("so3", "o3"):
            d, Rf = srnf_align(V, V @ R.T + rng.normal(size=3), F, group)
            check(f"{name} {group}: d(A, RA + t) (2 sin(rho/2) formula; floor ~sqrt(eps))", d, 1e-7)
            check(f"{name} {group}: fitted R vs R", float(np.abs(Rf - R.T).max()), 1e-12)
            qa = srnf(V, F) / np.sqrt(face_areas(V, F).sum())
            qb = srnf(V @ R.T, F) / np.sqrt(face_areas(V, F).sum())
            check(f"{name} {group}: ||q_A - R_fit q_RA|| (direct)",
                  float(np.linalg.norm(qa - qb @ Rf.T)), 1e-13)
            d3 = srnf_distance(V, 3.0 * V, F, group)
            check(f"{name} {group}: d(A, 3A)", d3, 1e-7)
            Bsh = smooth_deformation(S0, rng)
            d, Rf = srnf_align(V, Bsh, F, group)
            qa = srnf(V / np.sqrt(face_areas(V, F).sum()), F)
            qb = srnf(Bsh / np.sqrt(face_areas(Bsh, F).sum()), F)
            check(f"{name} {group}: d(A, B)={d:.9f} vs ||q_A - R q_B|| direct",
                  abs(d - float(np.linalg.norm(qa - qb @ Rf.T))) / d, 1e-12)
            if group == "so3":
                check(f"{name} so3: det R - 1", abs(float(np.linalg.det(Rf)) - 1.0), 1e-12)
        # mirror: reflected vertices on the same faces give -P q, a proper rotation of q
        Pm = np.diag([-1.0, 1.0, 1.0])
        check(f"{name}: srnf(P A, F) = (-P) srnf(A, F)",
              _rel(srnf(V @ Pm.T, F), srnf(V, F) @ (-Pm).T), 1e-15)
        check(f"{name}: srnf(P A, F reversed) = P srnf(A, F)",
              _rel(srnf(V @ Pm.T, F[:, ::-1]), srnf(V, F) @ Pm.T), 1e-15)
        check(f"{name}: so3 d(A, P A) on the same F (= 0: -P is a rotation)",
              srnf_distance(V, V @ Pm.T, F, "so3"), 1e-7)
        # a rough shape whose fit needs a reflection: O(3) < SO(3)
        for seed in range(100):
            Rn = np.random.default_rng(seed).normal(size=V.shape)
            qa, qb = srnf(V, F), srnf(Rn, F)
            if np.linalg.det(qa.T @ qb) < 0:
                break
        so, o = srnf_distance(V, Rn, F, "so3"), srnf_distance(V, Rn, F, "o3")
        print(f"       {name}: rough shape (seed {seed}): so3 {so:.9f}, o3 {o:.9f}")
        check(f"{name}: rough shape with det M < 0: so3 - o3", so - o, 1e-6, ">=")
        for group, dval in (("so3", so), ("o3", o)):
            d, Rf = srnf_align(V, Rn, F, group)
            qa = srnf(V / np.sqrt(face_areas(V, F).sum()), F)
            qb = srnf(Rn / np.sqrt(face_areas(Rn, F).sum()), F)
            check(f"{name}: rough {group}: d vs direct ||q_A - R q_B||",
                  abs(d - float(np.linalg.norm(qa - qb @ Rf.T))) / d, 1e-12)
            # the fit is optimal: small rotations of R do not decrease the residual
            best = float(np.linalg.norm(qa - qb @ Rf.T))
            worse = min(float(np.linalg.norm(qa - qb @ (Rf @ random_small(rng)).T))
                        for _ in range(20))
            check(f"{name}: rough {group}: min over 20 perturbed R - d", worse - best, 0.0, ">=")

    print("laplacian scale: h = q on the unit sphere, sum |L q|^2 / m -> int |Delta x|^2 = 16 pi")
    for level in (3, 4):
        V, F = icosphere(level)
        lap = h2_terms(V, V, F)["laplacian"]
        print(f"       level {level}: {lap:.6f} vs 16 pi = {16 * np.pi:.6f}")
        check(f"level {level}: |laplacian / (16 pi) - 1|", abs(lap / (16 * np.pi) - 1), 0.02)

    print("SRNF reparametrization: tangent fields orthonormal, the step gradient vs central differences")
    V, F = icosphere(4)
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    sph = 2 * np.arctan2(np.einsum("fi,fi->f", a, np.cross(b, c)),
                         1 + np.einsum("fi,fi->f", a, b) + np.einsum("fi,fi->f", b, c)
                         + np.einsum("fi,fi->f", c, a))
    wq = np.zeros(len(V))
    np.add.at(wq, F.ravel(), np.repeat(sph / 3, 3))
    Ef = tangent_fields(3, V)
    gram = np.einsum("n,nai,nbi->ab", wq, Ef, Ef)
    check("tangent fields degree 3: max |Gram - I| (level-4 spherical-area quadrature)",
          float(np.abs(gram - np.eye(len(gram))).max()), 1e-4)
    V, F = icosphere(2)
    A = smooth_deformation(V, rng)
    BV = smooth_deformation(V, rng)
    psi = V + 0.1 * np.einsum("j,nji->ni", rng.normal(size=16) / 4, tangent_fields(2, V))
    BS = psi / np.linalg.norm(psi, axis=1)[:, None]
    c0 = 0.01 * rng.normal(size=30)
    e0, g0 = reparam_objective(A, F, BV, F, BS, V, 3, 1e-3, c0)
    worst = 0.0
    for _ in range(3):
        d = rng.normal(size=30)
        h = 1e-6
        fd = (reparam_objective(A, F, BV, F, BS, V, 3, 1e-3, c0 + h * d)[0]
              - reparam_objective(A, F, BV, F, BS, V, 3, 1e-3, c0 - h * d)[0]) / (2 * h)
        worst = max(worst, abs(fd - g0 @ d) / max(abs(g0 @ d), 1e-3))
    check("reparametrization step: |central difference - gradient| / |gradient|", worst, 1e-5)
    # A free-form step with two faces shrunk 80 % toward their centroids: the area barrier acts.
    c0 = 0.002 * rng.normal(size=V.shape)
    for f in F[[0, len(F) // 2]]:
        c0[f] = 0.8 * (V[f].mean(axis=0) - V[f])
    barrier = area_barrier(F, V, V + c0 - np.einsum("ni,ni->n", c0, V)[:, None] * V)[0]
    check("free-form step: the area barrier's value", barrier, 1e-4, ">=")
    c0 = c0.ravel()
    e0, g0 = reparam_objective(A, F, BV, F, BS, V, 0, 1e-3, c0)
    worst = 0.0
    for _ in range(3):
        d = rng.normal(size=c0.size)
        h = 1e-6
        fd = (reparam_objective(A, F, BV, F, BS, V, 0, 1e-3, c0 + h * d)[0]
              - reparam_objective(A, F, BV, F, BS, V, 0, 1e-3, c0 - h * d)[0]) / (2 * h)
        worst = max(worst, abs(fd - g0 @ d) / max(abs(g0 @ d), 1e-3))
    check("free-form step with the area barrier: |central difference - gradient| / |gradient|",
          worst, 1e-5)

    failed = results.count(False)
    print(f"elastic reference self-test: {len(results) - failed} of {len(results)} checks passed")
    return failed


def random_small(rng, angle=1e-3):
    """A rotation by `angle` about a random axis (Rodrigues)."""
    k = rng.normal(size=3)
    k /= np.linalg.norm(k)
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * Kx + (1 - np.cos(angle)) * Kx @ Kx


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--self-test", action="store_true", help="run the self-test and exit")
    args = ap.parse_args(argv)
    if not args.self_test:
        ap.print_help()
        return 0
    return 1 if self_test() else 0


if __name__ == "__main__":
    sys.exit(main())
