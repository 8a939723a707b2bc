"""PERMANOVA of sphereshape (``sphereshape.permanova``, the study's test) against scikit-bio's
``skbio.stats.distance.permanova`` (an independent implementation of Anderson 2001) on the same
distance matrices: the pseudo-F must agree to 1e-12 relative, the p-values (9,999 permutations
each, different random streams) within Monte-Carlo error (4 standard errors of the difference).
Also the leave-one-out 1-nearest-neighbour accuracy against a direct numpy computation.

Matrices: Euclidean distances of seeded random points in 2 to 4 groups (separated and not), and,
with ``--summary study/summary.json``, a real study's Kendall distance matrix and groups.
Prints one line per matrix and FAIL lines for any disagreement; exit 1 on failure.

Usage: python validation/permanova_check.py [--summary PATH]
"""

import argparse
import json
import sys

import numpy as np
from skbio import DistanceMatrix
from skbio.stats.distance import permanova as skbio_permanova

import sphereshape as ss

PERMUTATIONS = 9_999


def nn_accuracy(d, groups):
    d = np.array(d, dtype=float)
    np.fill_diagonal(d, np.inf)
    nearest = d.argmin(axis=1)  # ties to the lower index, as documented
    g = np.asarray(groups)
    return float(np.mean(g[nearest] == g))


def check(name, d, groups):
    ok = True
    ours = ss.permanova(d, groups, permutations=PERMUTATIONS, seed=1)
    ids = [f"m{i}" for i in range(len(groups))]
    theirs = skbio_permanova(DistanceMatrix(d, ids), list(groups), permutations=PERMUTATIONS, seed=2)
    f_ours, f_theirs = ours["pseudo_f"], float(theirs["test statistic"])
    p_ours, p_theirs = ours["p_value"], float(theirs["p-value"])
    rel = abs(f_ours - f_theirs) / max(abs(f_theirs), 1e-300)
    se = np.sqrt(p_ours * (1 - p_ours) / PERMUTATIONS + p_theirs * (1 - p_theirs) / PERMUTATIONS)
    # Both p-values are at least 1/(P+1); the difference of two such estimates near that floor
    # has at least the floor's resolution.
    tol = max(4 * se, 2.0 / (PERMUTATIONS + 1))
    nn = ss.nearest_neighbour(d, groups)["accuracy"]
    nn_ref = nn_accuracy(d, groups)
    print(f"{name}: N {len(groups)}, {ours['groups']} groups: pseudo-F {f_ours:.12g} (scikit-bio {f_theirs:.12g}, "
          f"rel. diff {rel:.1e}); p {p_ours:.4f} (scikit-bio {p_theirs:.4f}, |diff| {abs(p_ours - p_theirs):.4f} "
          f"<= {tol:.4f}); 1-NN {nn:.4f} (numpy {nn_ref:.4f})")
    if not rel <= 1e-12:
        print(f"FAIL {name}: pseudo-F differs from scikit-bio's by {rel:.3e} relative")
        ok = False
    if not abs(p_ours - p_theirs) <= tol:
        print(f"FAIL {name}: p-value {p_ours} against scikit-bio's {p_theirs} (tolerance {tol:.4f})")
        ok = False
    if nn != nn_ref:
        print(f"FAIL {name}: 1-NN accuracy {nn} against {nn_ref}")
        ok = False
    return ok


def random_case(rng, sizes, shift, dim=5):
    pts, groups = [], []
    for g, n in enumerate(sizes):
        pts.append(rng.normal(size=(n, dim)) + shift * g)
        groups += [f"g{g}"] * n
    x = np.vstack(pts)
    d = np.sqrt(((x[:, None, :] - x[None, :, :]) ** 2).sum(-1))
    d = 0.5 * (d + d.T)
    np.fill_diagonal(d, 0.0)
    return d, groups


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--summary", help="a study's summary.json: its distances and groups are checked too")
    a = ap.parse_args()
    rng = np.random.default_rng(20261223)
    ok = True
    for name, sizes, shift in [("two separated groups", [11, 10], 1.5), ("two mixed groups", [8, 9], 0.0),
                               ("three groups", [6, 7, 5], 0.6), ("four unequal groups", [3, 9, 4, 6], 0.8)]:
        d, g = random_case(rng, sizes, shift)
        ok &= check(name, d, g)
    if a.summary:
        s = json.load(open(a.summary))
        of = {m["name"]: m["group"] for m in s["shapes"]}
        groups = [of[n] for n in s["names"]]
        d = np.array(s["distances"])
        ok &= check(f"study {a.summary}", d, groups)
        stored = s.get("permanova")
        if stored:
            theirs = skbio_permanova(DistanceMatrix(d, s["names"]), groups, permutations=PERMUTATIONS, seed=3)
            rel = abs(stored["pseudo_f"] - float(theirs["test statistic"])) / float(theirs["test statistic"])
            print(f"study summary: stored pseudo-F {stored['pseudo_f']:.12g}, p {stored['p_value']:.4f}; "
                  f"scikit-bio {float(theirs['test statistic']):.12g}, p {float(theirs['p-value']):.4f}")
            if not rel <= 1e-12:
                print(f"FAIL study summary: the stored pseudo-F differs from scikit-bio's by {rel:.3e}")
                ok = False
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
