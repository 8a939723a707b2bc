"""Within- against between-family separation of a study's members under Kendall, SRNF and H².

Reads the remeshes over K that `sphereshape study ... -o DIR` writes (DIR/members/NAME_kL.npy)
and the groups of DIR/summary.json, and for each metric prints the ratio of the mean
between-group distance to the mean within-group distance and the leave-one-out
1-nearest-neighbour accuracy (sphereshape.nearest_neighbour). Kendall and SRNF are computed
over K of the study's level; H² (one path-straightening solve per pair) over the prefix of the
remeshes that is K of level --h2-level (the first 10*4^l + 2 vertices: K's levels are nested).

    python validation/elastic_separation.py DIR [--h2-level 3] [--json OUT.json]
"""

import argparse
import json
import os
import sys
import time

import numpy as np

import sphereshape as ss


def separation(d, groups):
    g = np.array(groups)
    same = g[:, None] == g[None, :]
    off = ~np.eye(len(g), dtype=bool)
    within = d[same & off].mean()
    between = d[~same].mean()
    nn = ss.nearest_neighbour(d, list(groups))
    return {"ratio": float(between / within), "within": float(within), "between": float(between),
            "nearest_neighbour": nn["accuracy"], "misclassified": [int(i) for i in nn["misclassified"]]}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("--h2-level", type=int, default=3)
    ap.add_argument("--json")
    a = ap.parse_args()
    s = json.load(open(os.path.join(a.dir, "summary.json")))
    level = s["options"]["level"]
    names, groups = [], []
    for m in s["shapes"]:
        if m["status"] == "ok":
            names.append(m["name"])
            groups.append(m["group"])
    clouds = [np.load(os.path.join(a.dir, "members", f"{n}_k{level}.npy")) for n in names]
    _, F = ss.icosphere(level)
    out = {"members": names, "groups": groups}
    for metric in ["kendall", "srnf"]:
        t = time.perf_counter()
        d = ss.distance_matrix(clouds, metric=metric, faces=F)
        out[metric] = separation(d, groups) | {"time_s": time.perf_counter() - t, "level": level}
    Vl, Fl = ss.icosphere(a.h2_level)
    small = [np.ascontiguousarray(c[: len(Vl)]) for c in clouds]
    for metric in ["kendall", "h2"]:
        t = time.perf_counter()
        d = ss.distance_matrix(small, metric=metric, faces=Fl)
        out[f"{metric}_level{a.h2_level}"] = separation(d, groups) | {"time_s": time.perf_counter() - t, "level": a.h2_level}
    for k, v in out.items():
        if isinstance(v, dict):
            print(f"{k:16s} between/within {v['ratio']:.4f}  1-NN {100 * v['nearest_neighbour']:.1f} %  "
                  f"misclassified {[names[i] for i in v['misclassified']]}  ({v['time_s']:.1f} s, K level {v['level']})")
    if a.json:
        json.dump(out, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    sys.exit(main())
