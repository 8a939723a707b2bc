#!/usr/bin/env python3
"""Independent reference metrics for a spherical parametrization written by
``sphereshape param``.

Written from the formula contract only (validation/README.md, section
"param_reference.py"), never from the Rust code, so that one mistake cannot hide
on both sides.

Usage (from the repository root):

    python validation/param_reference.py MESH OUT [--stats STATS.json]
        [--flatten exp|chord] [--rtol 1e-9] [--atol 0] [--json RESULT.json]
        [--energy NAME] [--stretch6-weight W]
    python validation/param_reference.py --self-test

MESH  the input surface (OBJ, triangles; ``v x y z`` / ``f i j k`` lines, 1-based,
      ``i/j/k`` and negative indices accepted).
OUT   the parametrization: same vertex count, identical faces, every vertex on
      the unit sphere (| |p| - 1 | <= 1e-12).

Contract (per triangle T, surface corners x0 x1 x2, sphere corners p0 p1 p2):
  * the surface is scaled by s = sqrt(4 pi / A_total) so that sum A_T = 4 pi;
  * arc(a, b) = atan2(|a x b|, a.b); spherical angle at a between b and c =
    atan2(|tb x tc|, tb.tc), tb = b - (a.b) a, tc = c - (a.c) a;
  * flatten "exp": k = argmin of the arcs l_i (l_i opposite vertex i, numpy
    argmin ties), k1 = k+1, k2 = k+2 (mod 3); L1 = arc(pk, pk1), L2 = arc(pk, pk2),
    theta = angle at pk; Md = [[L1, L2 cos theta], [0, L2 sin theta]];
    Ms = [[|e1|, e1.e2/|e1|], [0, |e1 x e2|/|e1|]], e1 = x_k1 - x_k, e2 = x_k2 - x_k;
  * flatten "chord": the same two upper-triangular frames with k = 0 from the
    planar triangles p0 p1 p2 and x0 x1 x2;
  * K = Md Ms^-1, d = det K = s1 s2, f = |K|_F^2 = s1^2 + s2^2;
  * log2 = ln^2 s1 + ln^2 s2, stretch = f/d^2, stretch6 = f/d^2 + w (f^3 - 3 d^2 f),
    symmetric_dirichlet = f + f/d^2, conformal = f/d; map energy = area-weighted
    mean over surface areas;
  * l2_efficiency = 4 pi / sum A_T stretch_T / 2; mean_angle_distortion =
    mean (f/d)/2; mean_abs_log_area_ratio = mean |ln d|; max_anisotropy = max s1/s2;
  * flips = #faces with det[p0, p1, p2] <= 0 (exact rational arithmetic when
    |float det| <= 1e-12); cover_degree = sum_T Omega_T / 4 pi with
    Omega_T = 2 atan2(det, 1 + p0.p1 + p1.p2 + p2.p0).

Numerics (equivalent to the contract formulas, chosen to avoid cancellation):
K is upper triangular, [[K00, K01], [0, K11]], so f - 2d = (K00-K11)^2 + K01^2 and
f + 2d = (K00+K11)^2 + K01^2 are formed without subtraction of near-equal
numbers; s1 = (sqrt(f+2d) + sqrt(f-2d))/2, s2 = d/s1, and
ln(s1/s2) = acosh(f/(2d)) = 2 atanh(sqrt(f-2d)/sqrt(f+2d)).  All sums use
math.fsum (correctly rounded, order independent).

Diagnostics (reported, not compared): exp_near_ties = faces whose two shortest arcs
agree to 1e-12 (relative), exp_tie_sensitivity = the largest relative change of a
compared figure when all of them start at the other tied corner.  The exp flattening
jumps at such ties, so an implementation whose arcs differ by an ulp may legitimately
differ there; a FAIL with a sensitivity above rtol is reported with a note.

Exit status: 0 all checks pass; 1 a comparison FAILs or OUT is not a valid
parametrization of MESH (faces differ, off the sphere); 2 bad input (missing or
unparsable file, bad stats JSON, unknown energy name).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from fractions import Fraction

import numpy as np

import objio

FOUR_PI = 4.0 * math.pi
ENERGY_NAMES = ("log2", "stretch", "stretch6", "symmetric_dirichlet", "conformal")
FLATTENS = ("exp", "chord")
DEFAULT_STRETCH6_WEIGHT = 1.0 / 3.0
UNIT_TOL = 1e-12
EXACT_DET_BAND = 1e-12
# Keys compared with an absolute tolerance (|a - b| <= rtol) instead of a relative one.
ABSOLUTE_KEYS = ("flips", "cover_degree")


class BadInput(Exception):
    """Unreadable or malformed input: exit status 2."""


class InvalidParam(Exception):
    """OUT is not a parametrization of MESH: exit status 1."""


# --------------------------------------------------------------------------- I/O


def read_obj(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) float64 and triangles (m, 3) int64 (0-based) of an OBJ file
    (``objio.read_obj``: numbers through float(), so a full-precision file round-trips
    exactly; polygons rejected); a malformed file is ``BadInput``."""
    try:
        return objio.read_obj(path)
    except objio.ObjError as exc:
        raise BadInput(str(exc)) from exc


def check_param(Vm: np.ndarray, Fm: np.ndarray, Vo: np.ndarray, Fo: np.ndarray) -> None:
    """Raise InvalidParam unless OUT has the same vertex count and faces and lies on S^2."""
    if len(Vo) != len(Vm):
        raise InvalidParam(f"OUT has {len(Vo)} vertices, MESH has {len(Vm)}")
    if Fo.shape != Fm.shape or not np.array_equal(Fo, Fm):
        if Fo.shape != Fm.shape:
            raise InvalidParam(f"OUT has {len(Fo)} faces, MESH has {len(Fm)}")
        bad = np.flatnonzero(np.any(Fo != Fm, axis=1))
        raise InvalidParam(
            f"faces differ in {len(bad)} rows (first: face {bad[0]}: MESH {Fm[bad[0]].tolist()} "
            f"vs OUT {Fo[bad[0]].tolist()}, 0-based)"
        )
    dev = np.abs(np.sqrt(np.einsum("ij,ij->i", Vo, Vo)) - 1.0)
    if not np.all(dev <= UNIT_TOL):
        i = int(np.argmax(dev))
        raise InvalidParam(
            f"{int(np.sum(~(dev <= UNIT_TOL)))} OUT vertices are off the unit sphere by more "
            f"than {UNIT_TOL:g} (worst: vertex {i}, | |p| - 1 | = {dev[i]:.3e})"
        )


# ---------------------------------------------------------------------- geometry


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def _norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(a, a))


def arc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Great-circle distance of unit vectors (rows)."""
    return np.arctan2(_norm(np.cross(a, b)), _dot(a, b))


def spherical_angle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Angle at a between the great circles towards b and c, in [0, pi]."""
    tb = b - _dot(a, b)[:, None] * a
    tc = c - _dot(a, c)[:, None] * a
    return np.arctan2(_norm(np.cross(tb, tc)), _dot(tb, tc))


def planar_frame(e1: np.ndarray, e2: np.ndarray):
    """Upper-triangular 2x2 frame [[|e1|, e1.e2/|e1|], [0, |e1 x e2|/|e1|]] as 3 columns."""
    l1 = _norm(e1)
    return l1, _dot(e1, e2) / l1, _norm(np.cross(e1, e2)) / l1


def _corners(P: np.ndarray, k: np.ndarray):
    """Rows P[t, k_t], P[t, k_t + 1], P[t, k_t + 2] (mod 3) of a (m, 3, 3) corner array."""
    idx = np.arange(len(P))
    return P[idx, k], P[idx, (k + 1) % 3], P[idx, (k + 2) % 3]


def sphere_arcs(P: np.ndarray) -> np.ndarray:
    """(m, 3): column i is the arc of the side opposite corner i."""
    return np.stack([arc(P[:, 1], P[:, 2]), arc(P[:, 2], P[:, 0]), arc(P[:, 0], P[:, 1])], axis=1)


def frames(X: np.ndarray, P: np.ndarray, flatten: str, k: np.ndarray | None = None):
    """(Md, Ms, k): the flattened sphere triangle and surface triangle frames, each as
    the tuple (M00, M01, M11) of upper-triangular 2x2 matrices, and the start corners.

    ``k`` may be forced (self-test); by default it follows the contract."""
    m = len(P)
    if flatten == "exp":
        if k is None:
            k = np.argmin(sphere_arcs(P), axis=1)
        pk, pk1, pk2 = _corners(P, k)
        L1 = arc(pk, pk1)
        L2 = arc(pk, pk2)
        th = spherical_angle(pk, pk1, pk2)
        Md = (L1, L2 * np.cos(th), L2 * np.sin(th))
    elif flatten == "chord":
        if k is None:
            k = np.zeros(m, dtype=np.int64)
        pk, pk1, pk2 = _corners(P, k)
        Md = planar_frame(pk1 - pk, pk2 - pk)
    else:
        raise BadInput(f"unknown flattening {flatten!r} (expected one of {FLATTENS})")
    xk, xk1, xk2 = _corners(X, k)
    Ms = planar_frame(xk1 - xk, xk2 - xk)
    return Md, Ms, k


def jacobian(Md, Ms):
    """K = Md Ms^-1 for upper-triangular frames: returns (K00, K01, K11), K10 = 0."""
    m00, m01, m11 = Md
    a, b, c = Ms
    K00 = m00 / a
    K01 = (m01 - m00 * b / a) / c
    K11 = m11 / c
    return K00, K01, K11


def invariants(K00, K01, K11):
    """d, f, s1, s2, (ln s1, ln s2) of upper-triangular 2x2 matrices (stable forms)."""
    d = K00 * K11
    f = K00 * K00 + K01 * K01 + K11 * K11
    f_minus = (K00 - K11) ** 2 + K01 * K01  # = f - 2d >= 0, no cancellation
    f_plus = (K00 + K11) ** 2 + K01 * K01  # = f + 2d
    s1 = 0.5 * (np.sqrt(f_plus) + np.sqrt(f_minus))
    s2 = d / s1
    ln_s1 = np.log(s1)
    ln_s2 = np.log(d) - ln_s1  # ln(s1/s2) = ln_s1 - ln_s2 = acosh(f / (2d))
    return d, f, s1, s2, (ln_s1, ln_s2)


def per_triangle_energies(d, f, logs, w):
    ln_s1, ln_s2 = logs
    inv_d2 = 1.0 / (d * d)
    return {
        "log2": ln_s1 * ln_s1 + ln_s2 * ln_s2,
        "stretch": f * inv_d2,
        "stretch6": f * inv_d2 + w * (f**3 - 3.0 * d * d * f),
        "symmetric_dirichlet": f + f * inv_d2,
        "conformal": f / d,
    }


def exact_det3(p0, p1, p2) -> Fraction:
    """det[p0, p1, p2] (rows as columns: p0 . (p1 x p2)) in exact rational arithmetic."""
    a = [Fraction(v) for v in p0]
    b = [Fraction(v) for v in p1]
    c = [Fraction(v) for v in p2]
    return (
        a[0] * (b[1] * c[2] - b[2] * c[1])
        - a[1] * (b[0] * c[2] - b[2] * c[0])
        + a[2] * (b[0] * c[1] - b[1] * c[0])
    )


def flip_mask(P: np.ndarray) -> tuple[np.ndarray, int]:
    """Faces with det[p0, p1, p2] <= 0 (exact near 0), and how many needed exact arithmetic."""
    det = _dot(P[:, 0], np.cross(P[:, 1], P[:, 2]))
    flipped = det <= 0.0
    near = np.flatnonzero(np.abs(det) <= EXACT_DET_BAND)
    for i in near.tolist():
        flipped[i] = exact_det3(*P[i].tolist()) <= 0
    return flipped, len(near)


def _wmean(weights: np.ndarray, values: np.ndarray) -> float:
    return math.fsum((weights * values).tolist()) / math.fsum(weights.tolist())


def _distortion_metrics(X, P, A, flatten, w, k=None) -> dict:
    """Energies and distortion figures of the affine maps X[t] -> flattened P[t]."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        Md, Ms, k = frames(X, P, flatten, k)
        d, f, s1, s2, logs = invariants(*jacobian(Md, Ms))
        E = per_triangle_energies(d, f, logs, w)
        return {
            "energies": {name: _wmean(A, E[name]) for name in ENERGY_NAMES},
            "l2_efficiency": FOUR_PI / (0.5 * math.fsum((A * E["stretch"]).tolist())),
            "mean_angle_distortion": _wmean(A, 0.5 * (f / d)),
            "mean_abs_log_area_ratio": _wmean(A, np.abs(np.log(d))),
            "max_anisotropy": float(np.max(s1 * s1 / d)),  # s1 / s2
            "_k": k,
            "_degenerate": ~(np.isfinite(d) & (d > 0) & np.isfinite(f) & (A > 0)),
        }


DISTORTION_KEYS = ("l2_efficiency", "mean_angle_distortion", "mean_abs_log_area_ratio",
                   "max_anisotropy")
TIE_RTOL = 1e-12  # "exp" start-corner near tie: (2nd shortest - shortest) <= TIE_RTOL * 2nd


def compute_metrics(
    Vm: np.ndarray,
    F: np.ndarray,
    Vo: np.ndarray,
    flatten: str = "exp",
    stretch6_weight: float = DEFAULT_STRETCH6_WEIGHT,
    energy_name: str = "log2",
) -> dict:
    """All metrics of the contract for the map MESH (Vm, F) -> OUT (Vo, F)."""
    energy_name = normalize_energy_name(energy_name)
    X0 = Vm[F]  # (m, 3, 3) surface corners
    P = Vo[F]  # (m, 3, 3) sphere corners
    area0 = 0.5 * _norm(np.cross(X0[:, 1] - X0[:, 0], X0[:, 2] - X0[:, 0]))
    total0 = math.fsum(area0.tolist())
    if not total0 > 0.0:
        raise BadInput("MESH has zero total area")
    scale = math.sqrt(FOUR_PI / total0)
    X = X0 * scale
    A = 0.5 * _norm(np.cross(X[:, 1] - X[:, 0], X[:, 2] - X[:, 0]))

    dm = _distortion_metrics(X, P, A, flatten, stretch6_weight)
    flipped, n_exact = flip_mask(P)
    det = _dot(P[:, 0], np.cross(P[:, 1], P[:, 2]))
    den = 1.0 + _dot(P[:, 0], P[:, 1]) + _dot(P[:, 1], P[:, 2]) + _dot(P[:, 2], P[:, 0])
    omega = 2.0 * np.arctan2(det, den)
    ell = sphere_arcs(P)
    angles = np.stack(
        [spherical_angle(P[:, c], P[:, (c + 1) % 3], P[:, (c + 2) % 3]) for c in range(3)], axis=1
    )
    out = {
        "energy_name": energy_name,
        "flatten": flatten,
        "stretch6_weight": stretch6_weight,
        "energy": dm["energies"][energy_name],
        "flips": int(np.count_nonzero(flipped)),
        "cover_degree": math.fsum(omega.tolist()) / FOUR_PI,
        "l2_efficiency": dm["l2_efficiency"],
        "energies": dm["energies"],
        "mean_angle_distortion": dm["mean_angle_distortion"],
        "mean_abs_log_area_ratio": dm["mean_abs_log_area_ratio"],
        "max_anisotropy": dm["max_anisotropy"],
        "min_spherical_angle_deg": float(np.degrees(np.min(angles))),
        "max_arc_rad": float(np.max(ell)),
        # bookkeeping (not compared)
        "n_vertices": int(len(Vm)),
        "n_faces": int(len(F)),
        "surface_scale": scale,
        "n_exact_det": n_exact,
        "n_degenerate": int(np.count_nonzero(dm["_degenerate"])),
        "exp_near_ties": 0,
        "exp_tie_sensitivity": 0.0,
    }
    if flatten == "exp":
        # The exp flattening depends on the start corner, and jumps where the two shortest
        # arcs tie.  Count the near ties and measure how much the figures move when every
        # near-tied face starts at its other tied corner instead (an implementation whose
        # arcs differ by a few ulps may break those ties the other way).
        order = np.argsort(ell, axis=1, kind="stable")
        srt = np.take_along_axis(ell, order, axis=1)
        near = srt[:, 1] - srt[:, 0] <= TIE_RTOL * srt[:, 1]
        out["exp_near_ties"] = int(np.count_nonzero(near))
        if near.any():
            k = dm["_k"]
            k_alt = k.copy()
            # the other tied corner: whichever of the two shortest is not argmin's choice
            k_alt[near] = np.where(order[near, 0] == k[near], order[near, 1], order[near, 0])
            alt = _distortion_metrics(X, P, A, flatten, stretch6_weight, k_alt)
            rel = [_reldiff(alt["energies"][n], dm["energies"][n]) for n in ENERGY_NAMES]
            rel += [_reldiff(alt[key], dm[key]) for key in DISTORTION_KEYS]
            out["exp_tie_sensitivity"] = max(rel)
    return out


def _reldiff(a: float, b: float) -> float:
    scale = max(abs(a), abs(b))
    if not math.isfinite(scale):
        return 0.0 if (a == b or (math.isnan(a) and math.isnan(b))) else math.inf
    return 0.0 if scale == 0.0 else abs(a - b) / scale


def normalize_energy_name(name: str) -> str:
    n = str(name).strip().lower().replace("-", "_").replace(" ", "_")
    if n not in ENERGY_NAMES:
        raise BadInput(f"unknown energy name {name!r} (expected one of {ENERGY_NAMES})")
    return n


# -------------------------------------------------------------------- comparison


def _num(x):
    if x is None:
        return float("nan")
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise BadInput(f"stats value {x!r} is not a number")
    return float(x)


def compare(ours: dict, stats: dict, rtol: float, atol: float = 0.0):
    """Rows (key, ours, rust, diff, ok).  diff is absolute for ABSOLUTE_KEYS, else
    |a - b| / max(|a|, |b|); a row passes when diff <= rtol or |a - b| <= atol.  A value
    missing from the stats fails; non-finite values (JSON null) match only non-finite."""
    rows = []
    for key in ("energy_name", "flatten"):
        rv = stats.get(key)
        if key == "energy_name" and rv is not None:
            try:
                rv_n = normalize_energy_name(rv)
            except BadInput:
                rv_n = rv
        else:
            rv_n = rv
        rows.append((key, ours[key], rv, None, rv_n == ours[key]))
    pairs = [("energy", ours["energy"], stats.get("energy", KeyError))]
    for key in ("flips", "cover_degree", "l2_efficiency"):
        pairs.append((key, ours[key], stats.get(key, KeyError)))
    rust_en = stats.get("energies")
    if not isinstance(rust_en, dict):
        rust_en = {}
    for name in ENERGY_NAMES:
        pairs.append((f"energies.{name}", ours["energies"][name], rust_en.get(name, KeyError)))
    for key in ("mean_angle_distortion", "mean_abs_log_area_ratio", "max_anisotropy"):
        pairs.append((key, ours[key], stats.get(key, KeyError)))
    for key, a, b in pairs:
        if b is KeyError:
            rows.append((key, a, "MISSING", None, False))
            continue
        b = _num(b)
        a = float(a)
        if not (math.isfinite(a) and math.isfinite(b)):
            ok = (not math.isfinite(b)) and (not math.isfinite(a)) and (
                math.isnan(b) or math.isnan(a) or a == b
            )
            rows.append((key, a, b, None, ok))
            continue
        diff_abs = abs(a - b)
        diff = diff_abs if key in ABSOLUTE_KEYS else _reldiff(a, b)
        rows.append((key, a, b, diff, diff <= rtol or diff_abs <= atol))
    return rows


def _fmt(x) -> str:
    if isinstance(x, float):
        return f"{x:.17g}"
    return str(x)


def print_table(rows, rtol: float) -> None:
    print(f"\ncomparison with the Rust stats (rtol {rtol:g}; flips, cover_degree absolute)")
    print(f"{'key':<30} {'ours (python)':>24} {'rust':>24} {'diff':>10}  result")
    for key, a, b, diff, ok in rows:
        ds = "" if diff is None else f"{diff:.2e}"
        print(f"{key:<30} {_fmt(a):>24} {_fmt(b):>24} {ds:>10}  {'PASS' if ok else 'FAIL'}")


def print_metrics(m: dict) -> None:
    print(f"faces {m['n_faces']}, vertices {m['n_vertices']}, flatten {m['flatten']}, "
          f"surface scale {m['surface_scale']:.17g}, stretch6 weight {m['stretch6_weight']:.17g}")
    print(f"  energy ({m['energy_name']}) {m['energy']:.17g}")
    for name in ENERGY_NAMES:
        print(f"  energies.{name:<20} {m['energies'][name]:.17g}")
    for key in ("flips", "cover_degree", "l2_efficiency", "mean_angle_distortion",
                "mean_abs_log_area_ratio", "max_anisotropy", "min_spherical_angle_deg",
                "max_arc_rad"):
        print(f"  {key:<29} {_fmt(m[key])}")
    print(f"  (faces decided in exact arithmetic: {m['n_exact_det']}; degenerate faces, "
          f"d <= 0 or non-finite or zero surface area: {m['n_degenerate']})")
    if m["flatten"] == "exp":
        print(f"  exp start-corner near ties: {m['exp_near_ties']} faces; largest relative "
              f"change of a compared figure if they all started at the other tied corner: "
              f"{m['exp_tie_sensitivity']:.2e}")
    if m["n_degenerate"]:
        print("  WARNING: degenerate faces make the energies inf/nan")


def _json_safe(obj):
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items() if not k.startswith("_")}
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


# --------------------------------------------------------------------- self-test


def _svd_reference(X: np.ndarray, P: np.ndarray, flatten: str, w: float, areas=None):
    """Independent per-face computation: tangent-plane coordinates built from orthonormal
    bases (log map for "exp"), K from numpy inv, singular values from numpy.linalg.svd.
    Start corner for "exp" from arccos arcs (may break exact ties differently)."""
    m = len(P)
    idx = np.arange(m)

    def coords(o, q1, q2):  # 2D coordinates of q1, q2 in the plane frame at o, q1 on +x
        u = q1 - o
        u = u / np.linalg.norm(u, axis=1)[:, None]
        v = (q2 - o) - np.einsum("ij,ij->i", q2 - o, u)[:, None] * u
        v = v / np.linalg.norm(v, axis=1)[:, None]
        M = np.empty((m, 2, 2))
        M[:, 0, 0] = np.einsum("ij,ij->i", q1 - o, u)
        M[:, 1, 0] = 0.0
        M[:, 0, 1] = np.einsum("ij,ij->i", q2 - o, u)
        M[:, 1, 1] = np.einsum("ij,ij->i", q2 - o, v)
        return M

    if flatten == "exp":
        def chord_arc(a, b):  # 2 asin(|a - b| / 2): accurate for short arcs
            return 2 * np.arcsin(np.clip(np.linalg.norm(a - b, axis=1) / 2, 0, 1))

        arcs = np.stack([chord_arc(P[:, (i + 1) % 3], P[:, (i + 2) % 3]) for i in range(3)], 1)
        k = np.argmin(arcs, axis=1)
        pk, pk1, pk2 = P[idx, k], P[idx, (k + 1) % 3], P[idx, (k + 2) % 3]

        def log_map(o, q):  # Riemannian log at o
            tq = q - np.einsum("ij,ij->i", o, q)[:, None] * o
            n = np.linalg.norm(tq, axis=1)
            return tq * (chord_arc(o, q) / n)[:, None]

        Md = coords(np.zeros_like(pk), log_map(pk, pk1), log_map(pk, pk2))
    else:
        k = np.zeros(m, dtype=np.int64)
        pk, pk1, pk2 = P[:, 0], P[:, 1], P[:, 2]
        Md = coords(pk, pk1, pk2)
    xk, xk1, xk2 = X[idx, k], X[idx, (k + 1) % 3], X[idx, (k + 2) % 3]
    Ms = coords(xk, xk1, xk2)
    K = Md @ np.linalg.inv(Ms)
    sv = np.linalg.svd(K, compute_uv=False)
    s1, s2 = sv[:, 0], sv[:, 1]
    E = {
        "log2": np.log(s1) ** 2 + np.log(s2) ** 2,
        "stretch": s1**-2 + s2**-2,
        "stretch6": s1**-2 + s2**-2 + w * (s1**6 + s2**6),
        "symmetric_dirichlet": s1**2 + s2**2 + s1**-2 + s2**-2,
        "conformal": s1 / s2 + s2 / s1,
    }
    return s1, s2, E, k


def reference_stats(Vm, F, Vo, flatten="exp", w=DEFAULT_STRETCH6_WEIGHT, energy_name="log2"):
    """A stats JSON computed independently (per-face SVD, trimesh areas, numpy sums,
    np.linalg.det sign for flips, Girard's theorem for the solid angles), for testing
    the comparison path."""
    import trimesh

    surf = trimesh.Trimesh(Vm, F, process=False)
    s = np.sqrt(4 * np.pi / surf.area)
    X = Vm[F] * s
    A = surf.area_faces * s * s
    P = Vo[F]
    s1, s2, E, _ = _svd_reference(X, P, flatten, w)
    en = {n: float(np.sum(A * E[n]) / np.sum(A)) for n in ENERGY_NAMES}
    det = np.linalg.det(P)  # rows p0, p1, p2: det of the transpose, same value
    # solid angle by Girard's theorem: |Omega| = angle sum - pi, sign of det
    ang = 0.0
    for j in range(3):
        a, b, cc = P[:, j], P[:, (j + 1) % 3], P[:, (j + 2) % 3]
        tb = _unit(b - np.sum(a * b, axis=1)[:, None] * a)
        tc = _unit(cc - np.sum(a * cc, axis=1)[:, None] * a)
        ang = ang + np.arccos(np.clip(np.sum(tb * tc, axis=1), -1, 1))
    omega = np.sign(det) * (ang - np.pi)
    return {
        "energy_name": energy_name,
        "flatten": flatten,
        "energy": en[energy_name],
        "flips": int(np.sum(det <= 0)),
        "cover_degree": float(np.sum(omega) / (4 * np.pi)),
        "l2_efficiency": float(4 * np.pi / np.sum(A * (s1**-2 + s2**-2) / 2)),
        "energies": en,
        "mean_angle_distortion": float(np.sum(A * (s1 / s2 + s2 / s1) / 2) / np.sum(A)),
        "mean_abs_log_area_ratio": float(np.sum(A * np.abs(np.log(s1 * s2))) / np.sum(A)),
        "max_anisotropy": float(np.max(s1 / s2)),
    }


def _hp_invariants(x, p, flatten, digits=60):
    """(d, f) of one face in decimal arithmetic with `digits` digits (exact input floats),
    x, p: 3x3 nested lists ordered from the start corner.  Used by the self-test."""
    from decimal import Decimal as Dec, localcontext

    with localcontext() as ctx:
        ctx.prec = digits
        eps = Dec(10) ** -(digits - 2)

        def atan(z):
            if z < 0:
                return -atan(-z)
            n = 0
            while z > Dec("0.01"):  # atan z = 2 atan(z / (1 + sqrt(1 + z^2)))
                z = z / (1 + (1 + z * z).sqrt())
                n += 1
            total, term, i, z2 = Dec(0), z, 1, z * z
            while abs(term) / i > eps:
                total += term / i
                term, i = -term * z2, i + 2
            return total * 2**n

        def atan2(y, x_):
            if x_ > 0:
                return atan(y / x_)
            pi = 4 * atan(Dec(1))
            return pi / 2 if x_ == 0 else atan(y / x_) + pi

        def dot(a, b):
            return sum((u * v for u, v in zip(a, b)), Dec(0))

        def cross(a, b):
            return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]

        def sub(a, b):
            return [u - v for u, v in zip(a, b)]

        def frame(e1, e2):
            l1 = dot(e1, e1).sqrt()
            return l1, dot(e1, e2) / l1, dot(cross(e1, e2), cross(e1, e2)).sqrt() / l1

        x = [[Dec(v) for v in row] for row in x]
        p = [[Dec(v) for v in row] for row in p]
        if flatten == "exp":
            def arc_(a, b):
                c = cross(a, b)
                return atan2(dot(c, c).sqrt(), dot(a, b))

            L1, L2 = arc_(p[0], p[1]), arc_(p[0], p[2])
            tb = sub(p[1], [dot(p[0], p[1]) * v for v in p[0]])
            tc = sub(p[2], [dot(p[0], p[2]) * v for v in p[0]])
            c = cross(tb, tc)
            sn, cs = dot(c, c).sqrt(), dot(tb, tc)
            h = (sn * sn + cs * cs).sqrt()
            m00, m01, m11 = L1, L2 * cs / h, L2 * sn / h
        else:
            m00, m01, m11 = frame(sub(p[1], p[0]), sub(p[2], p[0]))
        a, b, c_ = frame(sub(x[1], x[0]), sub(x[2], x[0]))
        K00, K01, K11 = m00 / a, (m01 - m00 * b / a) / c_, m11 / c_
        return float(K00 * K11), float(K00 * K00 + K01 * K01 + K11 * K11)


def _unit(V):
    return V / np.linalg.norm(V, axis=1)[:, None]


def self_test() -> bool:
    import os
    import tempfile

    import trimesh

    rng = np.random.default_rng(12345)
    results = []

    def check(name, ok, detail=""):
        results.append(bool(ok))
        print(f"[{'PASS' if ok else 'FAIL'}] {name}" + (f"  ({detail})" if detail else ""))

    # 1. closed forms vs per-triangle SVD, random triangles, both flattenings
    m = 20000
    X = rng.normal(size=(m, 3, 3))
    P = np.empty((m, 3, 3))
    c = _unit(rng.normal(size=(m, 3)))
    for j in range(3):  # small-to-large spherical triangles around a random centre
        P[:, j] = _unit(c + rng.uniform(0.05, 1.5, size=(m, 1)) * rng.normal(size=(m, 3)))
    w = 0.37
    for flatten in FLATTENS:
        Md, Ms, k = frames(X, P, flatten)
        d, f, s1, s2, logs = invariants(*jacobian(Md, Ms))
        E = per_triangle_energies(d, f, logs, w)
        r1, r2, RE, rk = _svd_reference(X, P, flatten, w)
        # inv(Ms) + SVD lose ~eps * (s1/s2)^2 relative accuracy: compare where s1/s2 < 100
        sel = (rk == k) & (s1 / s2 < 100)
        worst = max(float(np.max(np.abs(E[n] - RE[n])[sel] / np.maximum(RE[n][sel], 1.0)))
                    for n in ENERGY_NAMES)
        sv = max(float(np.max(np.abs(s1 / r1 - 1)[sel])), float(np.max(np.abs(s2 / r2 - 1)[sel])))
        check(f"{flatten}: closed forms (f, d) == numpy SVD, random faces", worst < 1e-9 and sv < 1e-9,
              f"{int(sel.sum())}/{m} faces (same start corner, s1/s2 < 100): max |diff|/max(E, 1) "
              f"energies {worst:.1e}, singular values {sv:.1e}")
        # 60-digit decimal evaluation of the same formulas on 40 faces (incl. slivers)
        worst_hp = 0.0
        for i in rng.choice(m, 40, replace=False).tolist():
            kk = int(k[i])
            order = [kk, (kk + 1) % 3, (kk + 2) % 3]
            hd, hf = _hp_invariants(X[i, order].tolist(), P[i, order].tolist(), flatten)
            cond = 1.0 + (s1[i] / s2[i]) ** 2
            worst_hp = max(worst_hp, abs(d[i] / hd - 1) / cond, abs(f[i] / hf - 1) / cond)
        check(f"{flatten}: (d, f) == 60-digit decimal evaluation, 40 random faces",
              worst_hp < 1e-13, f"max rel err / (1 + (s1/s2)^2) = {worst_hp:.1e}")
        # contract form of log2 (clipped acosh) vs the stable form
        acl = np.arccosh(np.maximum(f / (2 * d), 1.0))
        log2_contract = 0.5 * (np.log(d) ** 2 + acl**2)
        dabs = np.abs(log2_contract - E["log2"])
        drel = float(np.max(dabs / np.maximum(E["log2"], 1.0)))
        check(f"{flatten}: log2 stable form == clipped-acosh contract form", drel < 1e-12,
              f"max |diff| / max(log2, 1) {drel:.1e}, max abs diff where log2 < 1e-3: "
              f"{float(np.max(dabs[E['log2'] < 1e-3], initial=0)):.1e}")
        # Gram-matrix route: eigenvalues of Gs^-1 Gd are s1^2, s2^2
        if flatten == "chord":
            Es = np.stack([X[:, 1] - X[:, 0], X[:, 2] - X[:, 0]], axis=2)
            Ed = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]], axis=2)
            Gs = np.swapaxes(Es, 1, 2) @ Es
            Gd = np.swapaxes(Ed, 1, 2) @ Ed
            ev = np.sort(np.linalg.eigvals(np.linalg.solve(Gs, Gd)).real, axis=1)
            err = float(np.max(np.abs(np.sqrt(ev[:, ::-1]) / np.stack([s1, s2], 1) - 1)))
            check("chord: singular values == sqrt(eig(Gs^-1 Gd)) (Gram route)", err < 1e-8,
                  f"max rel err {err:.1e}")
            # chord result does not depend on the start corner
            for kk in (1, 2):
                dk, _, _, _, logk = invariants(*jacobian(*frames(X, P, "chord", np.full(m, kk))[:2]))
                err = max(float(np.max(np.abs(logk[0] - logs[0]))), float(np.max(np.abs(dk / d - 1))))
                check(f"chord: start corner {kk} gives the same (d, ln s1)", err < 1e-8,
                      f"max err {err:.1e}")

    # 2. exp flattening at ties of the two shortest arcs.  Mirror-symmetric sphere
    # triangles p0 = (a, -b, c), p1 = (a, b, c), p2 = (x, 0, z) have l0 == l1 bit for bit.
    m2 = 4000
    a_ = rng.uniform(0.5, 1.0, m2)
    b_ = rng.uniform(0.01, 0.3, m2)
    ang = rng.uniform(0.05, 0.5, m2)
    p0 = _unit(np.stack([a_, -b_, np.zeros(m2)], 1))
    p1 = p0 * np.array([1.0, -1.0, 1.0])
    p2 = np.stack([np.cos(ang), np.zeros(m2), np.sin(ang)], 1)
    p2 = p2 * np.array([[1.0, 0.0, 1.0]]) / np.linalg.norm(p2, axis=1)[:, None]
    Pi = np.stack([p0, p1, p2], axis=1)
    Xi = rng.normal(size=(m2, 3, 3))
    ell = sphere_arcs(Pi)
    tied = (ell[:, 0] == ell[:, 1]) & (ell[:, 0] < ell[:, 2])
    _, _, k = frames(Xi, Pi, "exp")
    check("exp: exact tie l0 == l1 (shortest) -> start corner 0 (argmin semantics)",
          tied.sum() > 0 and np.all(k[tied] == 0), f"{int(tied.sum())}/{m2} exact ties")
    # the flattening is discontinuous there: starting at the other tied corner gives a
    # different K (the planar triangles are mirror images with two labels swapped)
    d0 = invariants(*jacobian(*frames(Xi, Pi, "exp", np.zeros(m2, np.int64))[:2]))[1]
    d1 = invariants(*jacobian(*frames(Xi, Pi, "exp", np.ones(m2, np.int64))[:2]))[1]
    jump = np.abs(d1 / d0 - 1)[tied]
    check("exp: the other tied start corner changes |K|_F^2 (tie-break is significant)",
          float(np.median(jump)) > 1e-6,
          f"median rel jump of |K|_F^2 {float(np.median(jump)):.1e}, max {float(np.max(jump)):.1e}")

    # 3. exact determinant
    cases = [
        ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0), 0),
        ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), 1),
        ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, -1.0), -1),
        ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (1.0, 1e-300, 5e-324), 1),
    ]
    ok = all((lambda dv: (dv > 0) - (dv < 0))(exact_det3(a, b, cc)) == s for a, b, cc, s in cases)
    check("exact det sign on hand cases (incl. 0 and subnormal)", ok)
    # near-degenerate random triples: exact sign == integer-scaled sign (independent route)
    wrong = 0
    agree = True
    for _ in range(300):
        a = _unit(rng.normal(size=(1, 3)))[0]
        b = _unit(rng.normal(size=(1, 3)))[0]
        cc = _unit((a * rng.uniform() + b * rng.uniform() + 1e-16 * rng.normal(size=3))[None])[0]
        ex = exact_det3(a.tolist(), b.tolist(), cc.tolist())
        # independent: scale to integers by 2^1100 (all |coords| >= 2^-1074 or 0)
        ints = [[int(Fraction(x) * 2**1100) for x in row] for row in (a, b, cc)]
        (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = ints
        di = a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)
        agree &= ((ex > 0) - (ex < 0)) == ((di > 0) - (di < 0))
        fl = float(np.dot(a, np.cross(b, cc)))
        wrong += ((fl > 0) - (fl < 0)) != ((ex > 0) - (ex < 0))
    check("exact det sign == integer-scaled determinant on 300 near-coplanar triples", agree,
          f"float sign wrong in {wrong}/300")

    # 4. mesh-level checks on an icosphere
    ico = trimesh.creation.icosphere(subdivisions=3)
    V, F = np.asarray(ico.vertices, dtype=np.float64), np.asarray(ico.faces, dtype=np.int64)
    V = _unit(V)
    base = {}
    for flatten in FLATTENS:
        mm = compute_metrics(V, F, V, flatten)
        base[flatten] = mm
        check(f"icosphere->itself ({flatten}): flips 0, cover_degree 1",
              mm["flips"] == 0 and abs(mm["cover_degree"] - 1) < 1e-12,
              f"log2 {mm['energies']['log2']:.3e}, stretch {mm['energies']['stretch']:.6f}, "
              f"conformal {mm['energies']['conformal']:.9f}, l2_eff {mm['l2_efficiency']:.9f}, "
              f"cover {mm['cover_degree']:.15f}")
    mm = base["chord"]
    s = mm["surface_scale"]
    check("icosphere->itself (chord): K = R/s, log2 = 2 ln^2 s, conformal = 2",
          abs(mm["energies"]["log2"] / (2 * math.log(s) ** 2) - 1) < 1e-6
          and abs(mm["energies"]["conformal"] - 2) < 1e-12,
          f"s = {s:.12f}, 2 ln^2 s = {2 * math.log(s) ** 2:.6e}")
    mirror = V * np.array([-1.0, 1.0, 1.0])
    mm = compute_metrics(V, F, mirror, "exp")
    check("mirrored OUT: flips = all faces, cover_degree = -1",
          mm["flips"] == len(F) and abs(mm["cover_degree"] + 1) < 1e-12,
          f"flips {mm['flips']}/{len(F)}, cover {mm['cover_degree']:.15f}; energies unchanged: "
          f"{abs(mm['energies']['log2'] / base['exp']['energies']['log2'] - 1):.1e}")
    # invariances on an ellipsoid blob with a non-trivial map
    ell_V = V * np.array([2.0, 1.0, 1.0])
    Vo = _unit(ell_V)
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    R *= np.sign(np.linalg.det(R))
    ref = {fl: compute_metrics(ell_V, F, Vo, fl) for fl in FLATTENS}
    keys = ["l2_efficiency", "mean_angle_distortion", "mean_abs_log_area_ratio",
            "max_anisotropy"] + [f"energies.{n}" for n in ENERGY_NAMES]

    def get(mx, key):
        return mx["energies"][key[9:]] if key.startswith("energies.") else mx[key]

    def maxrel(m1, m2):
        return max(abs(get(m1, kk) / get(m2, kk) - 1) for kk in keys)

    for fl in FLATTENS:
        variants = {
            "rotated OUT": compute_metrics(ell_V, F, Vo @ R.T, fl),
            "scaled+translated+rotated MESH": compute_metrics(7.5 * ell_V @ R.T + 3.0, F, Vo, fl),
            "cyclically rotated face corners": compute_metrics(ell_V, np.roll(F, 1, axis=1), Vo, fl),
        }
        for vname, mv in variants.items():
            err = maxrel(mv, ref[fl])
            check(f"ellipsoid ({fl}): invariant under {vname}",
                  err < 1e-9 and mv["flips"] == 0 and abs(mv["cover_degree"] - 1) < 1e-12,
                  f"max rel diff {err:.1e}")

    # 5. comparison path and CLI, with an independently computed stats JSON
    with tempfile.TemporaryDirectory(prefix="param_reference_selftest_") as tmp:
        mesh_p, out_p = os.path.join(tmp, "mesh.obj"), os.path.join(tmp, "out.obj")
        objio.write_obj(mesh_p, ell_V, F)
        objio.write_obj(out_p, Vo, F)
        for fl in FLATTENS:
            for en in ("log2", "stretch6"):
                st = reference_stats(ell_V, F, Vo, fl, DEFAULT_STRETCH6_WEIGHT, en)
                sp = os.path.join(tmp, f"stats_{fl}_{en}.json")
                with open(sp, "w") as fh:
                    json.dump(st, fh)
                rc = main([mesh_p, out_p, "--stats", sp, "--json", os.path.join(tmp, "r.json")],
                          quiet=True)
                rows = compare(compute_metrics(ell_V, F, Vo, fl, energy_name=en), st, 1e-9)
                worst = max(r[3] for r in rows if r[3] is not None)
                check(f"CLI vs independent SVD stats ({fl}, energy {en}): exit 0", rc == 0,
                      f"worst diff {worst:.1e}")
        st = reference_stats(ell_V, F, Vo, "exp")
        st_bad = dict(st, energies=dict(st["energies"], conformal=st["energies"]["conformal"] * (1 + 1e-8)))
        with open(os.path.join(tmp, "bad.json"), "w") as fh:
            json.dump(st_bad, fh)
        rc = main([mesh_p, out_p, "--stats", os.path.join(tmp, "bad.json")], quiet=True)
        check("CLI: perturbed stats (1e-8 relative) -> exit 1", rc == 1)
        st_missing = {k: v for k, v in st.items() if k != "max_anisotropy"}
        with open(os.path.join(tmp, "missing.json"), "w") as fh:
            json.dump(st_missing, fh)
        rc = main([mesh_p, out_p, "--stats", os.path.join(tmp, "missing.json")], quiet=True)
        check("CLI: stats without a key -> exit 1", rc == 1)
        rc = main([mesh_p, out_p, "--stats", os.path.join(tmp, "bad.json"), "--flatten", "chord"],
                  quiet=True)
        check("CLI: --flatten chord against exp stats -> exit 1", rc == 1)
        # OUT off the sphere, faces changed, missing file, garbage
        objio.write_obj(os.path.join(tmp, "off.obj"), Vo * (1 + 1e-11), F)
        rc = main([mesh_p, os.path.join(tmp, "off.obj")], quiet=True)
        check("CLI: OUT off the unit sphere by 1e-11 -> exit 1", rc == 1)
        F2 = F.copy()
        F2[5] = F2[5, [0, 2, 1]]
        objio.write_obj(os.path.join(tmp, "faces.obj"), Vo, F2)
        rc = main([mesh_p, os.path.join(tmp, "faces.obj")], quiet=True)
        check("CLI: OUT with a reoriented face -> exit 1", rc == 1)
        rc = main([mesh_p, os.path.join(tmp, "nonexistent.obj")], quiet=True)
        check("CLI: missing OUT file -> exit 2", rc == 2)
        with open(os.path.join(tmp, "garbage.json"), "w") as fh:
            fh.write("{not json")
        rc = main([mesh_p, out_p, "--stats", os.path.join(tmp, "garbage.json")], quiet=True)
        check("CLI: malformed stats JSON -> exit 2", rc == 2)
        # round trip of the full-precision writer/reader
        V2, F3 = read_obj(out_p)
        check("OBJ round trip is bit exact", np.array_equal(V2, Vo) and np.array_equal(F3, F))

    n_fail = results.count(False)
    print(f"\nself-test: {len(results) - n_fail}/{len(results)} checks passed")
    return n_fail == 0


# -------------------------------------------------------------------------- main


def main(argv=None, quiet: bool = False) -> int:
    ap = argparse.ArgumentParser(
        description="Independent reference metrics for a sphereshape spherical parametrization.")
    ap.add_argument("mesh", nargs="?", help="input surface OBJ")
    ap.add_argument("out", nargs="?", help="parametrization OBJ written by `sphereshape param`")
    ap.add_argument("--stats", help="Rust stats JSON to compare with")
    ap.add_argument("--flatten", choices=FLATTENS,
                    help="default: the stats' `flatten` key, else exp")
    ap.add_argument("--rtol", type=float, default=1e-9)
    ap.add_argument("--atol", type=float, default=0.0,
                    help="optional absolute floor for the relative keys (default 0: off)")
    ap.add_argument("--json", dest="json_out", help="write our metrics here")
    ap.add_argument("--energy", help="energy reported as `energy` (default: the stats' "
                    "`energy_name`, else log2)")
    ap.add_argument("--stretch6-weight", type=float, default=None,
                    help=f"w of stretch6 (default: the stats' `stretch6_weight` if present, "
                    f"else 1/3)")
    ap.add_argument("--self-test", action="store_true", help="run the built-in checks and exit")
    args = ap.parse_args(argv)

    if args.self_test:
        return 0 if self_test() else 1
    if not args.mesh or not args.out:
        ap.print_usage(sys.stderr)
        print("param_reference: MESH and OUT are required", file=sys.stderr)
        return 2

    log = (lambda *a, **k: None) if quiet else print
    t0 = time.perf_counter()
    try:
        stats = None
        if args.stats:
            try:
                with open(args.stats, "r", encoding="utf-8") as fh:
                    stats = json.load(fh)
            except (OSError, ValueError) as exc:
                raise BadInput(f"cannot read stats {args.stats}: {exc}") from exc
            if not isinstance(stats, dict):
                raise BadInput(f"stats {args.stats} is not a JSON object")
        flatten = args.flatten or (stats or {}).get("flatten") or "exp"
        if flatten not in FLATTENS:
            raise BadInput(f"stats flatten {flatten!r} is not one of {FLATTENS}")
        energy = args.energy or (stats or {}).get("energy_name") or "log2"
        energy = normalize_energy_name(energy)
        w = args.stretch6_weight
        if w is None:
            w = float((stats or {}).get("stretch6_weight", DEFAULT_STRETCH6_WEIGHT))
        Vm, Fm = read_obj(args.mesh)
        Vo, Fo = read_obj(args.out)
        t1 = time.perf_counter()
        check_param(Vm, Fm, Vo, Fo)
        metrics = compute_metrics(Vm, Fm, Vo, flatten, w, energy)
        t2 = time.perf_counter()
    except BadInput as exc:
        print(f"param_reference: bad input: {exc}", file=sys.stderr)
        return 2
    except InvalidParam as exc:
        print(f"param_reference: OUT is not a valid parametrization of MESH: {exc}",
              file=sys.stderr)
        return 1

    if not quiet:
        print_metrics(metrics)
        print(f"  time: read {t1 - t0:.3f} s, metrics {t2 - t1:.3f} s")
    if args.json_out:
        with open(args.json_out, "w", encoding="utf-8") as fh:
            json.dump(_json_safe(metrics), fh, indent=2, allow_nan=False)
            fh.write("\n")
    if stats is None:
        return 0
    try:
        rows = compare(metrics, stats, args.rtol, args.atol)
    except BadInput as exc:
        print(f"param_reference: bad stats: {exc}", file=sys.stderr)
        return 2
    if not quiet:
        print_table(rows, args.rtol)
    n_fail = sum(1 for r in rows if not r[4])
    if n_fail and metrics["exp_tie_sensitivity"] > args.rtol:
        log(f"note: {metrics['exp_near_ties']} faces are near start-corner ties of the exp "
            f"flattening, which alone can move the figures by up to "
            f"{metrics['exp_tie_sensitivity']:.1e} (relative) depending on the tie-break")
    log(f"\n{'PASS' if n_fail == 0 else 'FAIL'}: {len(rows) - n_fail}/{len(rows)} rows pass")
    return 0 if n_fail == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
