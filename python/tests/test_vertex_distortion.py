"""sphereshape.vertex_distortion: the per-vertex distortion of a map, against a numpy
computation from the formulas (singular values of each face's surface -> sphere Jacobian with
exponential-map flattening, area-weighted vertex means), and its refusals."""

import numpy as np
import pytest

import sphereshape as ss


def _arc(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))


def _reference(V, F, S):
    A = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    X = V * np.sqrt(4 * np.pi / A.sum())
    P = S[F]
    # The corner of the two longest arcs: opposite the shortest side.
    sides = np.stack([_arc(P[:, 1], P[:, 2]), _arc(P[:, 2], P[:, 0]), _arc(P[:, 0], P[:, 1])], 1)
    k = np.argmin(sides, axis=1)
    r = np.arange(len(F))
    pk, p1, p2 = P[r, k], P[r, (k + 1) % 3], P[r, (k + 2) % 3]
    t1 = p1 - np.einsum("ij,ij->i", p1, pk)[:, None] * pk
    t2 = p2 - np.einsum("ij,ij->i", p2, pk)[:, None] * pk
    th = np.arctan2(np.linalg.norm(np.cross(t1, t2), axis=1), np.einsum("ij,ij->i", t1, t2))
    L1, L2 = _arc(pk, p1), _arc(pk, p2)
    xk, x1, x2 = X[F[r, k]], X[F[r, (k + 1) % 3]], X[F[r, (k + 2) % 3]]
    e1, e2 = x1 - xk, x2 - xk
    n1 = np.linalg.norm(e1, axis=1)
    a, b, c = n1, np.einsum("ij,ij->i", e1, e2) / n1, np.linalg.norm(np.cross(e1, e2), axis=1) / n1
    out = []
    w = np.zeros(len(V))
    sums = np.zeros((len(V), 3))
    for t in range(len(F)):
        Md = np.array([[L1[t], L2[t] * np.cos(th[t])], [0.0, L2[t] * np.sin(th[t])]])
        Ms = np.array([[a[t], b[t]], [0.0, c[t]]])
        s1, s2 = np.linalg.svd(Md @ np.linalg.inv(Ms), compute_uv=False)
        vals = np.array([np.log(s1) ** 2 + np.log(s2) ** 2, (s1 / s2 + s2 / s1) / 2, np.log(s1 * s2)])
        area = a[t] * c[t] / 2
        for v in F[t]:
            w[v] += area
            sums[v] += area * vals
        out.append(vals)
    return sums / w[:, None]


def test_vertex_distortion_matches_the_formulas():
    V, F = ss.icosphere(2)
    rng = np.random.default_rng(3)
    Vb = V * (1 + 0.2 * rng.random((len(V), 1))) * np.array([1.0, 0.7, 1.3])
    S, _ = ss.parametrize(Vb, F)
    got = ss.vertex_distortion(Vb, F, S)
    ref = _reference(Vb, F, S)
    for k, key in enumerate(["log2_energy", "angle_distortion", "log_area_ratio"]):
        assert got[key].shape == (len(V),)
        np.testing.assert_allclose(got[key], ref[:, k], rtol=1e-9, atol=1e-12)


def test_vertex_distortion_refuses_a_map_off_the_sphere():
    V, F = ss.icosphere(1)
    with pytest.raises(ValueError, match="norm"):
        ss.vertex_distortion(V, F, 2 * V)
    with pytest.raises(ValueError, match="points"):
        ss.vertex_distortion(V, F, V[:-1])
