"""The measured targets of the per-vertex tests (docs/results.md), on a study's arrays (the
members remeshed over K, ``members/*.npy``, of a study of the 11 horse poses of
family/sumner_horse_closed with the study's defaults, registration included: the poses share
one connectivity, but the study never reads it, so the members' correspondence over K is the
registration's, and its error is the noise floor of every per-vertex test):

1. planted effect: the 11 poses against the same 11 with a smooth bump, a displacement along
   each member's own vertex normals of 2 % of √area at a point on the side of a leg, fading to 0
   as (1 − (d/R)²)² over a geodesic radius R = 8 % of √area (d by Dijkstra on each member's K
   mesh); reported: the share of K's vertices inside the bump (d < R on the mean) flagged at
   family-wise α = 0.05 (T², normal t, TFCE of each), and the share outside;
2. the null: the 11 unbumped poses split into two random groups (5 and 6) ``--splits`` times,
   ``sphereshape.vertex_tests`` on each: the splits with any vertex flagged (the promise: at most
   5 + 4 of 100);
3. a covariate that carries the bump: each pose twice (groups balanced: one copy in each group),
   a random "age" per member in [0, 1] and a bump of 4 % · age of √area (2 % on average), the
   linear model of the normal displacement on group + age (``sphereshape.linear_model``): where
   the age term and the group term are found;
4. time: 10,000 permutations of the two-sample tests over K with the 22 members of 1., and the
   same run with one thread (``RAYON_NUM_THREADS=1`` in a subprocess) compared bit for bit.

With ``--local-radius R`` every test runs in local frames (``local_radius=R``: each member's
point after the rigid fit of its geodesic neighbourhood of radius R √area onto the mean's).

Usage: python validation/vertex_targets.py --study DIR [--permutations 10000] [--splits 100]
       [--null-permutations 999] [--skip-time] [--local-radius R]
Prints one line per figure; exits 1 if a target is missed (FAIL lines).
"""

import argparse
import hashlib
import json
import os
import pathlib
import subprocess
import sys
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

import sphereshape as ss

FAILS = []


def line(ok, text):
    print(("ok   " if ok else "FAIL ") + text)
    if not ok:
        FAILS.append(text)


def normals(X, F):
    n = np.zeros_like(X)
    c = np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]])
    for k in range(3):
        np.add.at(n, F[:, k], c)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def area(X, F):
    return 0.5 * np.linalg.norm(np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]]), axis=1).sum()


def geodesic_from(X, F, source):
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    w = np.linalg.norm(X[e[:, 0]] - X[e[:, 1]], axis=1)
    G = sp.coo_matrix((w, (e[:, 0], e[:, 1])), shape=(len(X), len(X))).tocsr()
    return dijkstra(G, directed=False, indices=source)


def bumped(X, F, source, amp_rel, radius_rel=0.08):
    s = np.sqrt(area(X, F))
    d = geodesic_from(X, F, source)
    R = radius_rel * s
    prof = np.where(d < R, (1 - (d / R) ** 2) ** 2, 0.0)
    return X + (amp_rel * s * prof)[:, None] * normals(X, F)


def load(study):
    summary = json.loads((study / "summary.json").read_text())
    names, clouds = [], []
    for m in summary["shapes"]:
        if m.get("status") == "ok":
            names.append(m["name"])
            clouds.append(np.load(study / m["remesh"]["points"]))
    level = summary["options"]["level"]
    return names, clouds, level


def bump_source(names, clouds):
    """A point on the outer side of a leg, by a fixed rule on the neutral pose (horse_ref, or
    the first member): among the points at 20–30 % of the height, at the rear (z below the
    middle), the one farthest out along +x."""
    X = clouds[names.index("horse_ref")] if "horse_ref" in names else clouds[0]
    y = (X[:, 1] - X[:, 1].min()) / np.ptp(X[:, 1])
    zmid = 0.5 * (X[:, 2].min() + X[:, 2].max())
    cand = np.where((y > 0.2) & (y < 0.3) & (X[:, 2] < zmid))[0]
    return int(cand[np.argmax(X[cand, 0])])


def fractions(flags, inside):
    return flags[inside].mean(), flags[~inside].mean()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--study", required=True, type=pathlib.Path)
    ap.add_argument("--permutations", type=int, default=10_000)
    ap.add_argument("--null-permutations", type=int, default=999)
    ap.add_argument("--splits", type=int, default=100)
    ap.add_argument("--skip-time", action="store_true")
    ap.add_argument("--local-radius", type=float, default=None)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    a = ap.parse_args()
    names, clouds, level = load(a.study)
    _, F = ss.icosphere(level)
    src = bump_source(names, clouds)
    planted = [bumped(X, F, src, 0.02) for X in clouds]
    members = clouds + planted
    groups = ["plain"] * len(clouds) + ["bumped"] * len(planted)
    if a.child:
        # One thread, the same run as the parent's timing: the hash of every p-value map.
        r = ss.vertex_tests(members, F, groups, permutations=a.permutations, seed=0, local_radius=a.local_radius)
        print(digest(r))
        return

    print(f"study {a.study}: {len(clouds)} members over K level {level} ({len(F) // 2 + 2} vertices); bump at vertex {src}")
    t = time.perf_counter()
    r = ss.vertex_tests(members, F, groups, permutations=a.permutations, seed=0, local_radius=a.local_radius)
    elapsed = time.perf_counter() - t
    mean = r["mean"]
    d = geodesic_from(mean, F, src)
    inside = d < 0.08 * np.sqrt(area(mean, F))
    print(f"planted bump: {inside.sum()} vertices inside (d < R on the mean), {a.permutations} permutations, {elapsed:.2f} s (alignment and 2 x TFCE included)")
    for m, what in (("hotelling", "T²"), ("normal", "normal t")):
        fi, fo = fractions(r[m]["p_fwe"] <= 0.05, inside)
        ti, to = fractions(r[m]["p_tfce"] <= 0.05, inside)
        print(f"  {what}: max-statistic {100 * fi:.1f} % inside, {100 * fo:.2f} % outside; TFCE {100 * ti:.1f} % inside, {100 * to:.2f} % outside; q ≤ 0.05 {100 * (r[m]['q'][inside] <= 0.05).mean():.1f} % inside")
    best = max(fractions(r[m][k] <= 0.05, inside) for m in ("hotelling", "normal") for k in ("p_fwe", "p_tfce"))
    fi, fo = fractions(r["hotelling"]["p_fwe"] <= 0.05, inside)
    line(fi >= 0.90 and fo <= 0.01, f"target (T² max-statistic): ≥ 90 % inside flagged ({100 * fi:.1f} %), ≤ 1 % outside ({100 * fo:.2f} %)")
    print(f"  best of the four maps: {100 * best[0]:.1f} % inside, {100 * best[1]:.2f} % outside")
    eff = r["effect"][inside]
    print(f"  effect inside: max {eff.max():.4f}, 2 % of √area = {0.02 * np.sqrt(area(mean, F)):.4f} (input units)")

    if not a.skip_time:
        h1 = digest(r)
        t = time.perf_counter()
        ss.two_sample_tests(list(r["points"]), mean, F, groups, permutations=10_000, seed=0)
        t_tfce = time.perf_counter() - t
        t = time.perf_counter()
        ss.two_sample_tests(list(r["points"]), mean, F, groups, permutations=10_000, seed=0, tfce=False)
        t_plain = time.perf_counter() - t
        print(f"time: 10,000 permutations, {len(members)} members, {len(mean)} vertices: {t_tfce:.2f} s with TFCE, {t_plain:.2f} s without ({os.cpu_count()} cores, shared)")
        line(t_tfce <= 10.0, f"target: ≤ 10 s for 10,000 permutations ({t_tfce:.2f} s with TFCE)")
        env = dict(os.environ, RAYON_NUM_THREADS="1")
        out = subprocess.run(
            [sys.executable, __file__, "--study", str(a.study), "--permutations", str(a.permutations), "--child", "1"]
            + (["--local-radius", str(a.local_radius)] if a.local_radius else []),
            env=env, capture_output=True, text=True, check=True,
        ).stdout.split()[-1]
        line(out == h1, f"bitwise equal on 1 thread and {os.cpu_count()}: {out[:16]} vs {h1[:16]}")

    # The null: random splits of the unbumped poses.
    rng = np.random.default_rng(2026)
    hits = {"T²": 0, "normal t": 0, "TFCE T²": 0, "TFCE t": 0, "any": 0}
    n = len(clouds)
    t = time.perf_counter()
    for s in range(a.splits):
        lab = np.array(["a"] * (n // 2) + ["b"] * (n - n // 2))
        rng.shuffle(lab)
        rr = ss.vertex_tests(clouds, F, list(lab), permutations=a.null_permutations, seed=s, local_radius=a.local_radius)
        f = {
            "T²": (rr["hotelling"]["p_fwe"] <= 0.05).any(),
            "normal t": (rr["normal"]["p_fwe"] <= 0.05).any(),
            "TFCE T²": (rr["hotelling"]["p_tfce"] <= 0.05).any(),
            "TFCE t": (rr["normal"]["p_tfce"] <= 0.05).any(),
        }
        for k, v in f.items():
            hits[k] += int(v)
        hits["any"] += int(any(f.values()))
    print(f"null: {a.splits} random splits of {n} poses, {a.null_permutations} permutations each ({time.perf_counter() - t:.1f} s): splits with a vertex flagged: " + ", ".join(f"{k} {v}" for k, v in hits.items()))
    # The promise: family-wise error 5 % with its Monte Carlo margin, 5 + 4 of 100 splits.
    limit = (0.05 + 0.04) * a.splits
    for k in ("T²", "normal t", "TFCE T²", "TFCE t"):
        line(hits[k] <= limit, f"target (null, {k}): at most {limit:.1f} of {a.splits} splits flag a vertex ({hits[k]})")

    # A covariate that carries the bump.
    rng = np.random.default_rng(7)
    age = rng.uniform(0, 1, 2 * n)
    cov_members = [bumped(X, F, src, 0.04 * age[i]) for i, X in enumerate(clouds + clouds)]
    cov_groups = ["a"] * n + ["b"] * n
    rc = ss.vertex_tests(cov_members, F, cov_groups, permutations=0, tfce=False, local_radius=a.local_radius)
    P = rc["points"]
    y = np.einsum("ivk,vk->iv", P - rc["mean"][None], rc["normals"])
    design = {"group": cov_groups, "age": age}
    d = geodesic_from(rc["mean"], F, src)
    inside = d < 0.08 * np.sqrt(area(rc["mean"], F))
    la = ss.linear_model(y, design, "age", permutations=a.permutations, seed=1)
    lg = ss.linear_model(y, design, "group", permutations=a.permutations, seed=2)
    ai, ao = fractions(la["p_fwe"] <= 0.05, inside)
    gi, go = fractions(lg["p_fwe"] <= 0.05, inside)
    print(f"covariate: age term flagged at {100 * ai:.1f} % of the bump's vertices, {100 * ao:.2f} % outside; group term {100 * gi:.1f} % inside, {100 * go:.2f} % outside")
    group_share = lg["flagged_fwe"] / len(y[0])
    line(ai >= 0.5 and ao <= 0.01 and group_share <= 0.01,
         f"target (covariate): the age term where the bump is (≥ 50 % inside, ≤ 1 % outside), the group term not (≤ 1 % of K: {100 * group_share:.2f} %)")
    if FAILS:
        sys.exit(1)


def digest(r):
    h = hashlib.sha256()
    for m in ("hotelling", "normal"):
        for k in ("statistic", "p", "p_fwe", "q", "tfce", "p_tfce", "null_max", "null_max_tfce"):
            h.update(np.ascontiguousarray(r[m][k]).tobytes())
    return h.hexdigest()


if __name__ == "__main__":
    main()
