"""Midpoint figures of geodesic paths written by `sphereshape geodesic ... -o DIR`.

For each DIR (frame_000.npy ... frame_T-1.npy and frame_000.obj for the faces), with every frame
scaled to unit area:
  * the length defect of the midpoint, mean over edges of |ln l_e(1/2) - (ln l_e(0) + ln l_e(1))/2|
    (zero when every edge length interpolates geometrically; a chord shortens a turning limb);
  * the midpoint's area (before scaling) against the endpoints' geometric mean;
  * the smallest face area along the path, relative to the mean face area of its frame.
Written from the definitions, independently of the Rust code.

    python validation/elastic_evidence.py DIR... [--json OUT.json]
    python validation/elastic_evidence.py --mean MEAN.npy --members A.npy B.npy ... --faces K.obj

With --mean: the mean's length defect against its members, every shape at unit area, the mean
over edges of |ln l_e(mean) - mean_i ln l_e(member i)| (zero when every edge of the mean is the
geometric mean of the members'), and its area against the members' geometric mean with every
shape at unit centroid size (a mean that shrinks its limbs loses area).
"""

import argparse
import glob
import json
import os
import sys

import numpy as np


def read_obj_faces(path):
    faces = []
    with open(path) as f:
        for line in f:
            if line.startswith("f "):
                faces.append([int(t.split("/")[0]) - 1 for t in line.split()[1:4]])
    return np.array(faces, dtype=np.int64)


def face_areas(v, f):
    return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)


def edges(f):
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def figures(d):
    paths = sorted(glob.glob(os.path.join(d, "frame_*.npy")))
    frames = [np.load(p) for p in paths]
    f = read_obj_faces(os.path.join(d, "frame_000.obj"))
    e = edges(f)
    areas = [face_areas(v, f).sum() for v in frames]
    unit = [v / np.sqrt(a) for v, a in zip(frames, areas)]
    loglen = [np.log(np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)) for v in unit]
    m = (len(frames) - 1) // 2
    if (len(frames) - 1) % 2:
        raise SystemExit(f"{d}: an odd number of frames is needed for a midpoint")
    defect = np.abs(loglen[m] - 0.5 * (loglen[0] + loglen[-1]))
    min_face = min(float((face_areas(v, f) * len(f)).min()) for v in unit)
    return {
        "dir": d,
        "frames": len(frames),
        "midpoint_length_defect": float(defect.mean()),
        "midpoint_length_defect_p95": float(np.percentile(defect, 95)),
        "midpoint_area_ratio": float(areas[m] / np.sqrt(areas[0] * areas[-1])),
        "min_face_area_rel": min_face,
    }


def load_points(p):
    if p.endswith(".npy"):
        return np.load(p)
    v = []
    with open(p) as f:
        for line in f:
            if line.startswith("v "):
                v.append([float(t) for t in line.split()[1:4]])
    return np.array(v)


def mean_figures(mean, members, f):
    e = edges(f)

    def unit_area_loglen(v):
        v = v / np.sqrt(face_areas(v, f).sum())
        return np.log(np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1))

    def area_at_unit_size(v):
        c = v - v.mean(axis=0)
        return face_areas(c / np.linalg.norm(c), f).sum()

    target = np.mean([unit_area_loglen(m) for m in members], axis=0)
    defect = np.abs(unit_area_loglen(mean) - target)
    geo = np.exp(np.mean([np.log(area_at_unit_size(m)) for m in members]))
    return {"mean_length_defect": float(defect.mean()), "mean_length_defect_p95": float(np.percentile(defect, 95)),
            "mean_area_ratio": float(area_at_unit_size(mean) / geo)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dirs", nargs="*")
    ap.add_argument("--json")
    ap.add_argument("--mean")
    ap.add_argument("--members", nargs="*")
    ap.add_argument("--faces")
    a = ap.parse_args()
    if a.mean:
        r = mean_figures(load_points(a.mean), [load_points(m) for m in a.members], read_obj_faces(a.faces))
        print(f"{a.mean}: defect {r['mean_length_defect']:.5f} (p95 {r['mean_length_defect_p95']:.4f}), "
              f"area {r['mean_area_ratio']:.4f}")
        return
    rows = [figures(d) for d in a.dirs]
    for r in rows:
        print(f"{r['dir']}: defect {r['midpoint_length_defect']:.5f} (p95 {r['midpoint_length_defect_p95']:.4f}), "
              f"area {r['midpoint_area_ratio']:.4f}, min face {r['min_face_area_rel']:.3e}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    sys.exit(main())
