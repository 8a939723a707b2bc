#!/usr/bin/env python3
"""Compares the elastic metrics of the Python module (sphereshape.srnf, srnf_distance, h2_norm2,
path_energy, path_energy_gradient) with the independent numpy reference elastic_reference.py,
written from docs/elastic.md and the papers it cites (Jermyn, Kurtek, Klassen & Srivastava,
ECCV 2012; Su, Bauer, Preston, Laga & Klassen, JMIV 2020; Hartman, Sukurdeep, Klassen, Charon &
Bauer, IJCV 2023).

Usage (from the repository root; a few seconds):
    validation/.venv/bin/python validation/elastic_check.py [--summary FILE.json] [--level 4]

On the icosphere K of level 4 (2,562 vertices, sphereshape.icosphere) with smooth test shapes
(radial bumps of low-degree polynomials plus an anisotropic stretch and shear, seeded), their
mirror images, a rough (random-vertex) shape and a random smooth tangent vector h:

* srnf: max |q_ss - q_ref| / max |q_ref| <= 1e-12 per shape;
* srnf_distance, so3 and o3, on smooth pairs, a shape against its mirror image (in
  correspondence through the reflection symmetry of K, and the reflected vertices on the same
  faces, whose SRNF is a proper rotation of the original's), a rigid copy (d = 0) and a rough
  shape whose fit needs a reflection (det M < 0): relative 1e-10, widened by the conditioning of
  d = sqrt(2 - 2c) (an error of 1e-14 in c moves d by 1e-14/d, at most sqrt(2e-14) ~ 1.4e-7);
* h2_norm2 per shape and path_energy of a 5-shape path (two shapes interpolated plus a smooth
  bump that vanishes at the endpoints), for the four presets (passed by name; also compared with
  the same numbers passed as a 6-tuple) and 2 random positive coefficient vectors: 1e-10;
* path_energy_gradient: its energy against the reference (1e-10) and its directional derivative
  along 3 random smooth directions of the whole path against a 4-point central difference
  (error O(eps^4)) of the reference path_energy: 1e-6;
* srnf_step_objective (one warp step of the SRNF reparametrization, its value and exact
  gradient; harmonic steps of degree 3 and 4 and two free-form steps, the second with two
  faces shrunk to about 4 % of their area so that the area barrier acts) against
  elastic_reference.reparam_objective on K of level 2: 1e-10;
* invariances through sphereshape: every shape of the path (and both endpoints of a 2-shape
  path) moved by the same rigid motion, and the path read backwards, leave path_energy
  unchanged: 1e-12.

Prints a table of every figure and `elastic check: all N checks passed`; exit 1 if a check
fails, 2 if sphereshape or one of its elastic functions is missing.
"""

import argparse
import json
import os
import sys
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import elastic_reference as ref  # noqa: E402

SEED = 20261207
REQUIRED = ("icosphere", "srnf", "srnf_distance", "h2_norm2", "path_energy",
            "path_energy_gradient")
TOL_SRNF = 1e-12
TOL_DIST = 1e-10
TOL_DIST_DC = 1e-14  # rounding allowed in c = tr(R^T M) for the conditioning of sqrt(2 - 2c)
TOL_H2 = 1e-10
TOL_PRESET_TUPLE = 1e-14
TOL_GRAD = 1e-6
TOL_INV = 1e-12
TOL_REPARAM = 1e-10
FD_EPS = 1e-3  # the directions are scaled to max |displacement| = 1; shapes are of size ~1


def load_module():
    try:
        import sphereshape as ss
    except ImportError as exc:
        print(f"elastic check: cannot import sphereshape: {exc}", file=sys.stderr)
        sys.exit(2)
    missing = [name for name in REQUIRED if not callable(getattr(ss, name, None))]
    if missing:
        print(f"elastic check: sphereshape has no function ss.{missing[0]}"
              + (f" (missing: {', '.join('ss.' + m for m in missing)})" if len(missing) > 1 else "")
              + f" ({getattr(ss, '__file__', '?')})", file=sys.stderr)
        sys.exit(2)
    return ss


class Table:
    def __init__(self):
        self.rows = []

    def add(self, group, case, reference, value, err, tol, note=""):
        ok = bool(np.isfinite(err) and err <= tol)
        self.rows.append({"group": group, "case": case,
                          "reference": None if reference is None else float(reference),
                          "sphereshape": None if value is None else float(value),
                          "error": float(err), "tol": float(tol), "ok": ok, "note": note})
        return ok

    def fail(self, group, case, note):
        self.rows.append({"group": group, "case": case, "reference": None, "sphereshape": None,
                          "error": float("inf"), "tol": 0.0, "ok": False, "note": note})

    def rel(self, group, case, reference, value, tol, note=""):
        err = abs(value - reference) / max(abs(reference), 1e-300)
        return self.add(group, case, reference, value, err, tol, note)

    def print(self):
        w = max(len(r["case"]) for r in self.rows)
        g = max(len(r["group"]) for r in self.rows)
        print(f"{'check':<{g}}  {'case':<{w}}  {'reference':>22}  {'sphereshape':>22}  "
              f"{'error':>9}  {'tol':>7}")
        for r in self.rows:
            fmt = lambda x: "-" if x is None else f"{x:.15g}"  # noqa: E731
            print(f"{r['group']:<{g}}  {r['case']:<{w}}  {fmt(r['reference']):>22}  "
                  f"{fmt(r['sphereshape']):>22}  {r['error']:9.2e}  {r['tol']:7.0e}  "
                  f"{'ok' if r['ok'] else 'FAIL'}{'  ' + r['note'] if r['note'] else ''}")


def call(table, check, case, fn, *args, **kwargs):
    """fn(*args, **kwargs), or None with a failed row when it raises."""
    try:
        return fn(*args, **kwargs)
    except Exception as exc:  # a failing call of the module is a failed check, not a crash
        table.fail(check, case, f"{type(exc).__name__}: {exc}")
        return None


def mirror_permutation(V0):
    """pi with V0[pi[v]] = P V0[v], P = diag(-1, 1, 1): the reflection symmetry of K."""
    P = np.diag([-1.0, 1.0, 1.0])
    dist, pi = cKDTree(V0).query(V0 @ P.T)
    if dist.max() > 1e-9 or len(np.unique(pi)) != len(V0):
        raise RuntimeError("the icosphere is not symmetric under x -> -x")
    return pi, P


def check_shape(name, V, F):
    a = ref.face_areas(V, F)
    vol = float(np.einsum("fi,fi->", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])) / 6)
    if a.min() <= 0 or vol <= 0:
        raise RuntimeError(f"test shape {name} is degenerate or inside out")


def fd_directional(energy, path, direction, eps=FD_EPS):
    """(8 (E(+e) - E(-e)) - (E(+2e) - E(-2e))) / (12 e): the derivative along direction, O(e^4)."""
    e = lambda s: energy(path + s * direction)  # noqa: E731
    return (8.0 * (e(eps) - e(-eps)) - (e(2 * eps) - e(-2 * eps))) / (12.0 * eps)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--summary", metavar="FILE.json", help="write every figure as JSON")
    ap.add_argument("--level", type=int, default=4, help="icosphere level (default 4)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    ss = load_module()
    table = Table()
    rng = np.random.default_rng(SEED)

    V0, F = ss.icosphere(args.level)
    V0 = np.asarray(V0, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    S0 = V0 / np.linalg.norm(V0, axis=1, keepdims=True)

    # ------------------------------------------------------------------ test shapes
    shapes = {
        "A": ref.smooth_deformation(S0, rng, amp=0.15),
        "B": ref.smooth_deformation(S0, rng, amp=0.2) + rng.normal(size=3),
        "C": ref.smooth_deformation(S0, rng, amp=0.25) @ ref.random_rotation(rng).T,
    }
    pi, P = mirror_permutation(S0)
    shapes["mirror(A)"] = shapes["A"][pi] @ P.T  # outward on F, in correspondence through K
    shapes["P A same F"] = shapes["A"] @ P.T      # faces inward; SRNF = (-P) q_A
    for seed in range(1000):
        rough = np.random.default_rng(SEED + seed).normal(size=V0.shape)
        if np.linalg.det(ref.srnf(shapes["A"], F).T @ ref.srnf(rough, F)) < 0:
            break
    shapes["rough"] = rough
    collapsed = shapes["A"].copy()
    collapsed[F[0, 2]] = collapsed[F[0, 0]]  # face 0 of zero area: q_0 = 0
    shapes["A, face 0 collapsed"] = collapsed
    for name in ("A", "B", "C", "mirror(A)"):
        check_shape(name, shapes[name], F)
    h = ref.smooth_field(S0, rng, amp=0.5)
    Rr = ref.random_rotation(rng)
    shapes["rigid(A)"] = shapes["A"] @ Rr.T + rng.normal(size=3)

    coeff_sets = [(name, name, ref.PRESETS[name]) for name in ref.PRESETS]
    for k in range(2):
        c = tuple(float(x) for x in rng.uniform(0.05, 3.0, 6))
        coeff_sets.append((f"random{k + 1}", c, c))

    # ------------------------------------------------------------------ srnf
    for name in ("A", "B", "C", "mirror(A)", "P A same F", "rough", "A, face 0 collapsed"):
        q_ref = ref.srnf(shapes[name], F)
        q = call(table, "srnf", name, ss.srnf, shapes[name], F)
        if q is None:
            continue
        q = np.asarray(q, dtype=np.float64)
        if q.shape != q_ref.shape:
            table.fail("srnf", name, f"shape {q.shape}, expected {q_ref.shape}")
            continue
        scale = float(np.abs(q_ref).max())
        table.add("srnf", name, scale, float(np.abs(q).max()),
                  float(np.abs(q - q_ref).max()) / scale, TOL_SRNF, "max|q|; error max|dq|/max|q|")

    # ------------------------------------------------------------------ srnf_distance
    pairs = [("A", "B"), ("A", "C"), ("B", "C"), ("A", "mirror(A)"), ("C", "mirror(A)"),
             ("A", "P A same F"), ("A", "rigid(A)"), ("A", "rough")]
    for a, b in pairs:
        for group in ("so3", "o3"):
            d_ref = ref.srnf_distance(shapes[a], shapes[b], F, group)
            case = f"d({a}, {b}) {group}"
            d = call(table, "srnf_distance", case, ss.srnf_distance, shapes[a], shapes[b], F,
                     group=group)
            if d is None:
                continue
            d = float(d)
            cond = min(TOL_DIST_DC / max(d_ref, 1e-300), np.sqrt(2 * TOL_DIST_DC))
            tol_abs = TOL_DIST * d_ref + cond
            err = abs(d - d_ref) / tol_abs * TOL_DIST  # scaled so that err <= TOL_DIST passes
            table.add("srnf_distance", case, d_ref, d, err, TOL_DIST,
                      f"|dd| {abs(d - d_ref):.1e} <= {tol_abs:.1e}")
    so, o = (ref.srnf_distance(shapes["A"], shapes["rough"], F, g) for g in ("so3", "o3"))
    table.add("srnf_distance", "ref: d(A, rough) so3 > o3 (det M < 0 branch)", so, o,
              0.0 if so - o > 1e-6 else 1.0, 0.0, "reference sanity")

    # ------------------------------------------------------------------ h2_norm2
    for name in ("A", "B", "C"):
        for cname, c_ss, c_ref in coeff_sets:
            g_ref = ref.h2_norm2(shapes[name], h, F, c_ref)
            case = f"G_{name}(h, h) {cname}"
            g = call(table, "h2_norm2", case, ss.h2_norm2, shapes[name], h, F, coefficients=c_ss)
            if g is not None:
                table.rel("h2_norm2", case, g_ref, float(g), TOL_H2)
            if isinstance(c_ss, str):
                gt = call(table, "h2_norm2", case + " as 6-tuple", ss.h2_norm2, shapes[name], h, F,
                          coefficients=tuple(c_ref))
                if g is not None and gt is not None:
                    table.rel("h2_norm2", case + " tuple vs name", float(g), float(gt),
                              TOL_PRESET_TUPLE)

    # ------------------------------------------------------------------ path_energy
    T = 5
    ts = np.linspace(0.0, 1.0, T)[:, None, None]
    bump = ref.smooth_field(S0, rng, amp=0.3)
    path = (1 - ts) * shapes["A"] + ts * shapes["B"] + np.sin(np.pi * ts) * bump[None]
    for i in range(T):
        check_shape(f"path[{i}]", path[i], F)
    path2 = np.stack([shapes["A"], shapes["B"]])
    Rm = ref.random_rotation(rng)
    tm = rng.normal(size=3) * 2
    moved = path @ Rm.T + tm
    moved2 = path2 @ Rm.T + tm
    directions = []
    for _ in range(3):
        d = np.stack([ref.smooth_field(S0, rng) for _ in range(T)])
        directions.append(d / np.abs(d).max())

    for cname, c_ss, c_ref in coeff_sets:
        e_ref = ref.path_energy(path, F, c_ref)
        case = f"E(path) {cname}"
        e = call(table, "path_energy", case, ss.path_energy, path, F, coefficients=c_ss)
        if e is not None:
            e = float(e)
            table.rel("path_energy", case, e_ref, e, TOL_H2)
        # invariances, through sphereshape only
        em = call(table, "invariance", f"rigid motion of the path {cname}", ss.path_energy,
                  moved, F, coefficients=c_ss)
        if e is not None and em is not None:
            table.rel("invariance", f"rigid motion of the path {cname}", e, float(em), TOL_INV)
        er = call(table, "invariance", f"reversed path {cname}", ss.path_energy, path[::-1].copy(),
                  F, coefficients=c_ss)
        if e is not None and er is not None:
            table.rel("invariance", f"reversed path {cname}", e, float(er), TOL_INV)
        e2 = call(table, "invariance", f"2-shape path {cname}", ss.path_energy, path2, F,
                  coefficients=c_ss)
        e2m = call(table, "invariance", f"2-shape path, endpoints moved {cname}", ss.path_energy,
                   moved2, F, coefficients=c_ss)
        if e2 is not None and e2m is not None:
            table.rel("invariance", f"2-shape path, endpoints moved {cname}", float(e2),
                      float(e2m), TOL_INV)
        # gradient
        res = call(table, "gradient", f"path_energy_gradient {cname}", ss.path_energy_gradient,
                   path, F, coefficients=c_ss)
        if res is None:
            continue
        try:
            eg, grad = res
            grad = np.asarray(grad, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            table.fail("gradient", f"path_energy_gradient {cname}", f"bad return value: {exc}")
            continue
        if grad.shape != path.shape:
            table.fail("gradient", f"path_energy_gradient {cname}",
                       f"gradient shape {grad.shape}, expected {path.shape}")
            continue
        table.rel("gradient", f"energy of path_energy_gradient {cname}", e_ref, float(eg), TOL_H2)
        energy = lambda p, c=c_ref: ref.path_energy(p, F, c)  # noqa: E731
        for k, direction in enumerate(directions):
            fd = fd_directional(energy, path, direction)
            an = float(np.sum(grad * direction))
            table.rel("gradient", f"dE.dir{k + 1} vs central difference {cname}", fd, an,
                      TOL_GRAD)

    # The SRNF reparametrization: one warp step's objective and gradient against the reference
    # on K of level 2 (B another smooth shape over a warped sphere map; base points warped once).
    Vr, Fr = ss.icosphere(2)
    Vr = np.asarray(Vr, dtype=np.float64)
    Fr = np.asarray(Fr, dtype=np.int64)
    A = ref.smooth_deformation(Vr, rng)
    BV = ref.smooth_deformation(Vr, rng)
    warp = Vr + 0.1 * np.einsum("j,nji->ni", rng.normal(size=16) / 4, ref.tangent_fields(2, Vr))
    BS = warp / np.linalg.norm(warp, axis=1)[:, None]
    base = Vr + 0.05 * np.einsum("j,nji->ni", rng.normal(size=16) / 4, ref.tangent_fields(2, Vr))
    base /= np.linalg.norm(base, axis=1)[:, None]
    # The last case shrinks two faces' corners 80 % toward their centroids (area ratio about
    # 0.04), so that the free-form step's area barrier acts on them.
    shrunk = 0.0 * base
    for f in Fr[[0, len(Fr) // 2]]:
        shrunk[f] = 0.8 * (base[f].mean(axis=0) - base[f])
    for degree, lam, group, shrink in ((3, 1e-3, "so3", False), (4, 0.0, "o3", False),
                                       (0, 1e-3, "o3", False), (0, 1e-3, "so3", True)):
        nb = 3 * len(Vr) if degree == 0 else 2 * degree * (degree + 2)
        c = (0.002 if degree == 0 else 0.01) * rng.normal(size=nb)
        case = f"degree {degree}, lambda {lam:g}, {group}"
        if shrink:
            c = c + shrunk.ravel()
            barrier = ref.area_barrier(Fr, base, base + shrunk)[0]
            case += f", area barrier {barrier:.3g}"
            if not barrier > 0.0:
                table.fail("reparam", f"srnf_step_objective {case}", "the barrier is not active")
        e_ref, g_ref = ref.reparam_objective(A, Fr, BV, Fr, BS, base, degree, lam, c, group)
        res = call(table, "reparam", f"srnf_step_objective {case}", ss.srnf_step_objective,
                   A, Fr, BV, Fr, BS, base, degree, lam, c, group)
        if res is None:
            continue
        e_ss, g_ss = res
        table.rel("reparam", f"objective {case}", e_ref, float(e_ss), TOL_REPARAM)
        g_ss = np.asarray(g_ss, dtype=np.float64)
        err = float(np.abs(g_ss - g_ref).max() / np.abs(g_ref).max())
        table.add("reparam", f"gradient max|diff|/max|ref| {case}", float(np.abs(g_ref).max()),
                  float(np.abs(g_ss).max()), err, TOL_REPARAM)

    elapsed = time.perf_counter() - t0
    table.print()
    failed = [r for r in table.rows if not r["ok"]]
    n = len(table.rows)
    if args.summary:
        with open(args.summary, "w") as fh:
            json.dump({"level": args.level, "vertices": int(len(V0)), "faces": int(len(F)),
                       "seconds": elapsed, "checks": n, "failed": len(failed),
                       "rows": table.rows}, fh, indent=1)
    if failed:
        print(f"elastic check: {len(failed)} of {n} checks FAILED ({elapsed:.1f} s)")
        return 1
    print(f"elastic check: all {n} checks passed ({elapsed:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
