#!/usr/bin/env python3
"""Evaluation of `sphereshape align` (automatic alignment of parametrizations by normal fields).

Two experiments, each driving the release binary and reading its JSON outputs:

1. different triangulations (--retriangulated MESH...): B = pymeshlab isotropic remeshing of A
   (a different vertex set and connectivity), moved by a seeded rigid motion; A and B are
   parametrized independently, B's sphere is aligned to A's at K level L, both are remeshed
   over K (B with its aligned sphere, and with its unaligned one as the identity baseline).
   The K point clouds are then in correspondence: after removing the rigid motion (least-squares
   rotation + translation of B's cloud onto A's, no scale), the mean distance between
   corresponding K points divided by sqrt(area A) measures the alignment.
2. ground truth (--family DIR --pairs ...): poses with identical connectivity; each pose is
   parametrized independently and aligned to the reference with `--ground-truth`, which reports the
   mean correspondence error / sqrt(area) of the identity, of R̂ and of the oracle rotation.
   With --enforce: aligned <= 1.5 x oracle and aligned < 0.5 x identity for every pair.

Writes OUT/align_eval.json and OUT/align_eval.md; prints the table.
"""

import argparse
import json
import os
import subprocess
import sys

import numpy as np

from objio import read_obj, write_obj


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"command failed ({r.returncode}): {' '.join(cmd)}\n{r.stderr}")
    return r.stdout


def area(v, f):
    return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1).sum()


def rigid_residual(a, b):
    """Mean |a_i - (Q b_i + t)| after the least-squares rotation Q (SO(3)) and translation t."""
    ca, cb = a.mean(0), b.mean(0)
    m = (a - ca).T @ (b - cb)
    u, _, wt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ wt))
    q = u @ np.diag([1, 1, d]) @ wt
    return np.linalg.norm(a - ca - (b - cb) @ q.T, axis=1).mean()


def seeded_rotation(seed):
    rng = np.random.default_rng(seed)
    qv = rng.normal(size=4)
    w, x, y, z = qv / np.linalg.norm(qv)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


EXTRA = []  # extra `align` arguments (--align-args), e.g. ["--select", "balanced", "--top", "6"]
# `param` arguments of every map (--param-args). Default: the pure log² energy, the maps the chain
# and the study make for shapes they put in correspondence (`param`'s own default adds
# remesh-aware terms weighted by the extrinsic curvature, which differ between poses).
PARAM = []


def retriangulated(bin_, mesh, out, level, seed):
    import pymeshlab

    name = os.path.splitext(os.path.basename(mesh))[0]
    d = os.path.join(out, f"retri_{name}")
    os.makedirs(d, exist_ok=True)
    va, fa = read_obj(mesh)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(va, fa))
    # Target edge length 1 % of the bounding-box diagonal: a different, isotropic triangulation
    # of about the same resolution as the paper meshes.
    ms.meshing_isotropic_explicit_remeshing(iterations=5, targetlen=pymeshlab.PercentageValue(1.0))
    vb = ms.current_mesh().vertex_matrix()
    fb = ms.current_mesh().face_matrix()
    rot = seeded_rotation(seed)
    vb = vb @ rot.T + np.array([0.3, -0.2, 0.1]) * np.linalg.norm(va.max(0) - va.min(0))
    a_path, b_path = os.path.join(d, "a.obj"), os.path.join(d, "b.obj")
    write_obj(a_path, va, fa)
    write_obj(b_path, vb, fb)
    chk = subprocess.run([bin_, "check", b_path], capture_output=True, text=True)
    if chk.returncode != 0:
        return {"mesh": name, "skipped": "isotropic remeshing is not a closed genus-0 surface: " + chk.stdout.strip().splitlines()[-1]}
    for x in ("a", "b"):
        run([bin_, "param", os.path.join(d, f"{x}.obj"), "-o", os.path.join(d, f"{x}_sphere.obj")] + PARAM)
    run([bin_, "align", a_path, os.path.join(d, "a_sphere.obj"), b_path, os.path.join(d, "b_sphere.obj"),
         "--level", str(level), "-o", os.path.join(d, "b_aligned.obj")] + EXTRA)
    st = json.load(open(os.path.join(d, "b_aligned.json")))
    clouds = {}
    for tag, sph in [("a", "a_sphere.obj"), ("b_aligned", "b_aligned.obj"), ("b_identity", "b_sphere.obj")]:
        src = a_path if tag == "a" else b_path
        out_obj = os.path.join(d, f"{tag}_k.obj")
        run([bin_, "remesh", src, os.path.join(d, sph), "--level", str(level), "-o", out_obj,
             "--npy", out_obj + ".npy", "--no-quality"])
        clouds[tag] = np.load(out_obj + ".npy")
    s = np.sqrt(area(va, fa))
    return {
        "mesh": name,
        "a_vertices": len(va),
        "b_vertices": len(vb),
        "level": level,
        "aligned_error": rigid_residual(clouds["a"], clouds["b_aligned"]) / s,
        "identity_error": rigid_residual(clouds["a"], clouds["b_identity"]) / s,
        "h": st["h"],
        "h_identity": st["h_identity"],
        "time_s": st["time_s"],
    }


def family(bin_, fam_dir, ref, poses, out, level):
    d = os.path.join(out, "family_" + os.path.basename(fam_dir.rstrip("/")))
    os.makedirs(d, exist_ok=True)
    rows = []
    sph = {}
    for p in [ref] + poses:
        src = os.path.join(fam_dir, p + ".obj")
        sph[p] = os.path.join(d, p + "_sphere.obj")
        if not os.path.exists(sph[p]):
            run([bin_, "param", src, "-o", sph[p]] + PARAM)
    for p in poses:
        o = os.path.join(d, f"{p}_aligned.obj")
        run([bin_, "align", os.path.join(fam_dir, ref + ".obj"), sph[ref], os.path.join(fam_dir, p + ".obj"),
             sph[p], "--level", str(level), "-o", o, "--ground-truth"] + EXTRA)
        st = json.load(open(os.path.splitext(o)[0] + ".json"))
        g = st["ground_truth"]
        rows.append({
            "family": os.path.basename(fam_dir.rstrip("/")),
            "pair": f"{ref} / {p}",
            "identity_error": g["identity_error"],
            "aligned_error": g["aligned_error"],
            "oracle_error": g["oracle_error"],
            "aligned_over_oracle": g["aligned_over_oracle"],
            "aligned_vs_oracle_deg": g["aligned_vs_oracle_deg"],
            "time_s": st["time_s"],
        })
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--level", type=int, default=5)
    ap.add_argument("--retriangulated", nargs="*", default=[], help="meshes relative to --data")
    ap.add_argument("--horse-poses", nargs="*", default=[], help="e.g. horse-01 horse-05")
    ap.add_argument("--cat-poses", nargs="*", default=[], help="e.g. cat-01 cat-05 (family/sumner_cat)")
    ap.add_argument("--spot-arap", action="store_true")
    ap.add_argument("--enforce", action="store_true")
    ap.add_argument("--param-args", default="--remesh-terms none",
                    help="arguments for every `param` run (default '--remesh-terms none': the maps of the chain and the study)")
    ap.add_argument("--align-args", default="", help="extra arguments for every `align` run, e.g. '--select balanced --top 6'")
    a = ap.parse_args()
    EXTRA.extend(a.align_args.split())
    PARAM.extend(a.param_args.split())
    os.makedirs(a.out, exist_ok=True)
    res = {"retriangulated": [], "ground_truth": []}
    for i, m in enumerate(a.retriangulated):
        res["retriangulated"].append(retriangulated(a.bin, os.path.join(a.data, m), a.out, a.level, 17 + i))
    if a.horse_poses:
        res["ground_truth"] += family(a.bin, os.path.join(a.data, "family/sumner_horse_closed"), "horse_ref",
                                      a.horse_poses, a.out, a.level)
    if a.cat_poses:
        res["ground_truth"] += family(a.bin, os.path.join(a.data, "family/sumner_cat"), "cat-reference",
                                      a.cat_poses, a.out, a.level)
    if a.spot_arap:
        fam = os.path.join(a.data, "family/spot_arap")
        poses = sorted(os.path.splitext(f)[0] for f in os.listdir(fam) if f.endswith(".obj"))
        res["ground_truth"] += family(a.bin, fam, poses[0], poses[1:], a.out, a.level)
    lines = []
    if res["retriangulated"]:
        lines += ["| mesh (B = isotropic remesh, rigidly moved) | V A / B | mean K-point error / sqrt(area): aligned | identity | align s |",
                  "|---|---|---|---|---|"]
        for r in res["retriangulated"]:
            if "skipped" in r:
                lines.append(f"| {r['mesh']} | skipped: {r['skipped']} | | | |")
            else:
                lines.append(f"| {r['mesh']} | {r['a_vertices']} / {r['b_vertices']} | {r['aligned_error']:.5f} | {r['identity_error']:.5f} | {r['time_s']:.3f} |")
        lines.append("")
    if res["ground_truth"]:
        lines += ["| pair | identity | aligned | oracle | aligned / oracle | R̂ vs oracle (°) | align s |",
                  "|---|---|---|---|---|---|---|"]
        for r in res["ground_truth"]:
            lines.append(f"| {r['pair']} | {r['identity_error']:.5f} | {r['aligned_error']:.5f} | {r['oracle_error']:.5f} | "
                         f"{r['aligned_over_oracle']:.3f} | {r['aligned_vs_oracle_deg']:.2f} | {r['time_s']:.3f} |")
    table = "\n".join(lines)
    print(table)
    json.dump(res, open(os.path.join(a.out, "align_eval.json"), "w"), indent=1)
    open(os.path.join(a.out, "align_eval.md"), "w").write(table + "\n")
    if a.enforce:
        bad = [r["pair"] for r in res["ground_truth"]
               if not (r["aligned_error"] <= 1.5 * r["oracle_error"] and r["aligned_error"] < 0.5 * r["identity_error"])]
        bad += [r["mesh"] for r in res["retriangulated"] if "skipped" not in r and not r["aligned_error"] < 0.5 * r["identity_error"]]
        if bad:
            sys.exit(f"alignment targets missed on: {', '.join(bad)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
