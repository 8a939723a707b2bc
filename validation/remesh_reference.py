#!/usr/bin/env python3
"""Independent check of `sphereshape remesh`, written from the definitions (not from the Rust code).

For a surface M, its spherical parametrization S (same faces, unit vertices) and a remesh R over
the icosphere K (the output of `sphereshape remesh M S --level L -o R`, with its stats R.json):

1. point location + interpolation: every K vertex k is located in a spherical triangle (a, b, c)
   of S (exact containment replaced here by determinant signs with a 1e-12 slack, candidates from
   a KD-tree of face centroids, then an exhaustive search for the rest); its barycentric
   coordinates are those of the central projection of k onto the chord plane, solved as the
   3x3 linear system [a b c] w = k, normalized to sum 1; the surface point is w . (A, B, C).
   Must match R's vertices to 1e-10 of the bounding-box diagonal (a point on an edge may be
   assigned to either face; the interpolated position is continuous there).
2. distances: the sample set of the definition (all vertices, the midpoint of every edge once,
   every face centroid) of R against M and of M against R, with libigl's exact
   point_mesh_squared_distance; two-sided Hausdorff (max) and pooled RMS, divided by M's
   bounding-box diagonal; must agree with R.json's hausdorff_rel and rms_rel to 1e-6 relative.
3. slivers: the smallest interior angle of every triangle of R, from its three corner angles
   (each arccos of the normalized dot product of the two edge vectors, clipped to [-1, 1]);
   the percentages of triangles with a smallest angle below 5 degrees and below 10 degrees must
   equal R.json's quality.remesh_quality.below_5deg_percent / below_10deg_percent, up to the
   triangles whose smallest angle lies within 1e-9 degrees of the threshold (where two correct
   angle formulas may round to opposite sides).

Writes validation/out/remesh_reference_<name>.json and exits 1 on any disagreement.
"""

import argparse
import json
import os
import sys

import igl
import numpy as np
from scipy.spatial import cKDTree

from objio import read_obj


def locate(S, F, K):
    """Face index and barycentric weights of each row of K in the spherical triangulation (S, F)."""
    A, B, C = S[F[:, 0]], S[F[:, 1]], S[F[:, 2]]
    cent = A + B + C
    cent /= np.linalg.norm(cent, axis=1)[:, None]
    tree = cKDTree(cent)
    _, cand = tree.query(K, k=min(24, len(F)))
    face = np.full(len(K), -1, dtype=np.int64)
    slack = 1e-12

    def inside(fi, q):
        a, b, c = A[fi], B[fi], C[fi]
        s0 = np.einsum("ij,ij->i", np.cross(b, c), q)
        s1 = np.einsum("ij,ij->i", np.cross(c, a), q)
        s2 = np.einsum("ij,ij->i", np.cross(a, b), q)
        return (s0 >= -slack) & (s1 >= -slack) & (s2 >= -slack)

    for j in range(cand.shape[1]):
        todo = face < 0
        if not todo.any():
            break
        idx = np.nonzero(todo)[0]
        ok = inside(cand[idx, j], K[idx])
        face[idx[ok]] = cand[idx[ok], j]
    exhaustive = int((face < 0).sum())
    for i in np.nonzero(face < 0)[0]:
        q = np.repeat(K[i][None, :], len(F), axis=0)
        hits = np.nonzero(inside(np.arange(len(F)), q))[0]
        if len(hits) == 0:
            raise SystemExit(f"K vertex {i} is in no spherical triangle: the sphere is not a cover")
        face[i] = hits[0]
    M = np.stack([A[face], B[face], C[face]], axis=2)  # columns a, b, c
    w = np.linalg.solve(M, K[:, :, None])[:, :, 0]
    w = np.clip(w, 0.0, None)
    w /= w.sum(axis=1)[:, None]
    return face, w, exhaustive


def samples(V, F):
    edges = []
    for i in range(3):
        a, b = F[:, i], F[:, (i + 1) % 3]
        keep = a < b
        edges.append(np.stack([a[keep], b[keep]], axis=1))
    # The definition's order (face by face, edge by edge) does not matter for max and RMS.
    E = np.concatenate(edges)
    mid = 0.5 * (V[E[:, 0]] + V[E[:, 1]])
    cen = V[F].mean(axis=1)
    return np.concatenate([V, mid, cen])


def min_angles_deg(V, F):
    """Smallest interior angle of every triangle (degrees), from arccos of the corner cosines."""
    P = V[F]
    out = []
    for i in range(3):
        u = P[:, (i + 1) % 3] - P[:, i]
        v = P[:, (i + 2) % 3] - P[:, i]
        c = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
        out.append(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
    return np.min(np.stack(out, axis=1), axis=1)


def share_check(m, threshold, rust_percent):
    """Percent below `threshold` and whether rust's value is within the borderline triangles."""
    n = len(m)
    ref = 100.0 * np.count_nonzero(m < threshold) / n
    borderline = 100.0 * np.count_nonzero(np.abs(m - threshold) <= 1e-9) / n
    return ref, abs(ref - rust_percent) <= borderline + 1e-12


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mesh", required=True)
    ap.add_argument("--sphere", required=True)
    ap.add_argument("--k", required=True, help="the icosphere K (sphereshape icosphere output)")
    ap.add_argument("--remesh", required=True)
    ap.add_argument("--stats", help="default: REMESH.json")
    ap.add_argument("--name", required=True)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "out"))
    a = ap.parse_args()

    V, F = read_obj(a.mesh)
    S, FS = read_obj(a.sphere)
    K, FK = read_obj(a.k)
    R, FR = read_obj(a.remesh)
    st = json.load(open(a.stats or os.path.splitext(a.remesh)[0] + ".json"))
    assert np.array_equal(F, FS), "sphere faces differ from the mesh faces"
    assert np.array_equal(FK, FR), "remesh faces differ from K's faces"
    diag = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))

    face, w, exhaustive = locate(S, F, K)
    P = np.einsum("ij,ijk->ik", w, V[F[face]])
    pos_err = float(np.abs(P - R).max() / diag)

    sr, sm = samples(R, FR), samples(V, F)
    d_rm = np.sqrt(igl.point_mesh_squared_distance(sr, V, F)[0])
    d_mr = np.sqrt(igl.point_mesh_squared_distance(sm, R, FR)[0])
    haus = max(d_rm.max(), d_mr.max()) / diag
    rms = np.sqrt((np.sum(d_rm**2) + np.sum(d_mr**2)) / (len(d_rm) + len(d_mr))) / diag
    rel_h = abs(haus - st["hausdorff_rel"]) / haus
    rel_r = abs(rms - st["rms_rel"]) / rms

    q = st["quality"]["remesh_quality"]
    m = min_angles_deg(R, FR)
    b5, ok5 = share_check(m, 5.0, q["below_5deg_percent"])
    b10, ok10 = share_check(m, 10.0, q["below_10deg_percent"])

    ok = pos_err <= 1e-10 and rel_h <= 1e-6 and rel_r <= 1e-6 and ok5 and ok10
    res = {
        "name": a.name,
        "k_vertices": len(K),
        "exhaustive_searches": exhaustive,
        "position_max_err_rel": pos_err,
        "hausdorff_rel_reference": haus,
        "hausdorff_rel_rust": st["hausdorff_rel"],
        "hausdorff_rel_diff": rel_h,
        "rms_rel_reference": rms,
        "rms_rel_rust": st["rms_rel"],
        "rms_rel_diff": rel_r,
        "below_5deg_percent_reference": b5,
        "below_5deg_percent_rust": q["below_5deg_percent"],
        "below_10deg_percent_reference": b10,
        "below_10deg_percent_rust": q["below_10deg_percent"],
        "ok": bool(ok),
    }
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, f"remesh_reference_{a.name}.json"), "w") as fh:
        json.dump(res, fh, indent=1)
    print(
        f"{a.name}: positions max err {pos_err:.2e} of diag; Hausdorff {haus:.6e} "
        f"(rust {st['hausdorff_rel']:.6e}, rel diff {rel_h:.1e}); RMS {rms:.6e} "
        f"(rel diff {rel_r:.1e}); min angle < 5 deg {b5:.4f} % (rust {q['below_5deg_percent']:.4f} %), "
        f"< 10 deg {b10:.4f} % (rust {q['below_10deg_percent']:.4f} %) -> {'OK' if ok else 'MISMATCH'}"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
