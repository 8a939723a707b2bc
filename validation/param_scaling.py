#!/usr/bin/env python3
"""Scaling of `sphereshape param` with the vertex count.

Loop-subdivides paper/spot_hr (11,533 V) once and twice with pymeshlab (about 46k and 184k
vertices; loop subdivision keeps the surface smooth, so every level is a realistic input), runs
`sphereshape param` on the three meshes and reports wall time against n and n log n.

    validation/.venv/bin/python validation/param_scaling.py [--bin target/release/sphereshape]
        [--data ../shared/data] [--out validation/out/scaling]

Writes OUT/scaling.json and prints a table. The growth check compares each time ratio with the
n log n ratio; it is reported, not enforced (timings are noisy on shared machines).
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", default="target/release/sphereshape")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--out", default="validation/out/scaling")
    ap.add_argument("--levels", type=int, default=2, help="subdivision levels beyond the input")
    args = ap.parse_args()
    src = Path(args.data) / "paper" / "spot_hr.obj"
    if not src.is_file():
        print(f"param_scaling: {src} not found", file=sys.stderr)
        return 2
    import pymeshlab

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meshes = [src]
    for level in range(1, args.levels + 1):
        ms = pymeshlab.MeshSet()
        ms.load_new_mesh(str(src))
        for _ in range(level):
            ms.meshing_surface_subdivision_loop(iterations=1, threshold=pymeshlab.PercentageValue(0))
        p = out / f"spot_hr_loop{level}.obj"
        ms.save_current_mesh(str(p), save_vertex_normal=False, save_wedge_texcoord=False, save_vertex_color=False)
        meshes.append(p)
    rows = []
    for m in meshes:
        res = out / (m.stem + "_sphere.obj")
        t0 = time.perf_counter()
        r = subprocess.run([args.bin, "param", str(m), "-o", str(res)], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if r.returncode != 0:
            print(r.stdout, r.stderr, file=sys.stderr)
            return 1
        stats = json.loads(Path(str(res) + ".json").read_text())
        rows.append({"mesh": m.name, "vertices": stats["vertices"], "time_s": stats["time_s"], "wall_s": wall,
                     "energy": stats["energy"], "flips": stats["flips"], "l2_efficiency": stats["l2_efficiency"]})
    print("| mesh | V | time s | t/t0 | n/n0 | (n log n)/(n0 log n0) | log2 E | flips |")
    print("|---|---|---|---|---|---|---|---|")
    n0, t0 = rows[0]["vertices"], rows[0]["time_s"]
    for r in rows:
        n = r["vertices"]
        r["time_ratio"] = r["time_s"] / t0
        r["nlogn_ratio"] = n * math.log(n) / (n0 * math.log(n0))
        print(f"| {r['mesh']} | {n} | {r['time_s']:.2f} | {r['time_ratio']:.2f} | {n / n0:.2f} | {r['nlogn_ratio']:.2f} | {r['energy']:.4f} | {r['flips']} |")
    (out / "scaling.json").write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
