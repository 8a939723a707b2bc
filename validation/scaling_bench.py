#!/usr/bin/env python3
"""Scaling of the stages with the vertex count: time and peak memory of `param`, `remesh` over K
level 8 (655,362 points) and `align` at K level 6, from 30k to about 1M vertices.

The meshes are paper/bunny_hr (29,834 V) and paper/armadillo (14,587 V) loop-subdivided by
pymeshlab (loop subdivision keeps the surface smooth, so every size is a realistic input):
bunny_hr 0, 1, 2 times (30k, 119k, 477k) and armadillo 1, 2, 3 times (58k, 233k, 933k). They are
generated into OUT, never committed. Every stage runs as its own `sphereshape` process; its time
(`time_s`, without file I/O) and peak resident memory (`peak_memory_bytes`) come from its stats
JSON, beside the wall time of the process.

`align` aligns each mesh's map to a rigidly moved copy of the mesh whose map is the same map
rotated: the aligned sphere must come back onto the original one (its largest distance to it is
reported as a check).

    validation/.venv/bin/python validation/scaling_bench.py [--bin target/release/sphereshape]
        [--data ../shared/data] [--out validation/out/scaling] [--max-vertices 1000000]

Writes OUT/scaling.json, OUT/scaling.md, OUT/scaling_time.png (log-log time per stage) and
OUT/scaling_memory.png (peak bytes per input vertex), and prints the table, the fitted exponents
(least squares of log t on log n over all meshes) and the peak bytes per vertex.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

SERIES = [("bunny_hr", [0, 1, 2]), ("armadillo", [1, 2, 3])]


def run_stage(cmd, stats_path):
    """Runs one stage as its own process; returns (wall seconds, its stats JSON). The stats carry
    `peak_memory_bytes`, the process's own high-water mark (VmHWM): the rusage a parent gets from
    `wait4` would include this Python process's memory, which Linux carries across fork + exec."""
    t0 = time.perf_counter()
    r = subprocess.run([str(c) for c in cmd], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} exited {r.returncode}: {r.stderr.strip()[-2000:]}")
    return wall, json.loads(Path(stats_path).read_text())


def subdivided(src: Path, times: int, out: Path) -> Path:
    if times == 0:
        return src
    p = out / f"{src.stem}_loop{times}.obj"
    if p.is_file():
        return p
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(src))
    for _ in range(times):
        ms.meshing_surface_subdivision_loop(iterations=1, threshold=pymeshlab.PercentageValue(0))
    ms.save_current_mesh(str(p), save_vertex_normal=False, save_wedge_texcoord=False, save_vertex_color=False)
    return p


def rotation(axis, angle):
    a = np.asarray(axis, float)
    a /= np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def fit_exponent(ns, ts):
    x, y = np.log(np.asarray(ns, float)), np.log(np.asarray(ts, float))
    slope, _ = np.polyfit(x, y, 1)
    return float(slope)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", default="target/release/sphereshape")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--out", default="validation/out/scaling")
    ap.add_argument("--max-vertices", type=int, default=1_000_000, help="skip meshes larger than this")
    args = ap.parse_args()
    import sphereshape as ss

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    binary = Path(args.bin).resolve()
    rows = []
    for name, levels in SERIES:
        src = Path(args.data) / "paper" / f"{name}.obj"
        if not src.is_file():
            print(f"scaling_bench: {src} not found", file=sys.stderr)
            return 2
        for lv in levels:
            mesh = subdivided(src, lv, out)
            V, F = ss.read_mesh(mesh)
            if len(V) > args.max_vertices:
                continue
            tag = mesh.stem
            row = {"mesh": tag, "vertices": int(len(V)), "faces": int(len(F))}
            sphere = out / f"{tag}_sphere.obj"
            wall, st = run_stage([binary, "param", mesh, "-o", sphere, "--quiet"], out / f"{tag}_sphere.json")
            row["param"] = {"time_s": st["time_s"], "wall_s": wall, "peak_bytes": st["peak_memory_bytes"], "energy": st["energy"],
                            "flips": st["flips"], "cover_degree": st["cover_degree"]}
            k8 = out / f"{tag}_k8.obj"
            wall, st = run_stage([binary, "remesh", mesh, sphere, "--level", "8", "-o", k8, "--no-quality", "--quiet"],
                                 out / f"{tag}_k8.json")
            row["remesh"] = {"time_s": st["time_s"], "wall_s": wall, "peak_bytes": st["peak_memory_bytes"]}
            k8.unlink()
            # The moved copy: B = R1 x with the map R2 s; aligning B's map to A's must give back s.
            S, _ = ss.read_mesh(sphere)
            r1, r2 = rotation([1, 2, 3], 0.7), rotation([-2, 1, 0.5], 2.1)
            b, b_sphere, b_aligned = out / f"{tag}_moved.obj", out / f"{tag}_moved_sphere.obj", out / f"{tag}_aligned.obj"
            ss.write_mesh(b, V @ r1.T, F)
            ss.write_mesh(b_sphere, S @ r2.T, F)
            wall, st = run_stage([binary, "align", mesh, sphere, b, b_sphere, "--level", "6", "-o", b_aligned, "--quiet"],
                                 out / f"{tag}_aligned.json")
            back, _ = ss.read_mesh(b_aligned)
            row["align"] = {"time_s": st["time_s"], "wall_s": wall, "peak_bytes": st["peak_memory_bytes"],
                            "max_distance_to_original_map": float(np.max(np.linalg.norm(back - S, axis=1)))}
            for p in (b, b_sphere, b_aligned):
                p.unlink()
            rows.append(row)
            print(json.dumps(row), flush=True)
    stages = ["param", "remesh", "align"]
    ns = [r["vertices"] for r in rows]
    fits = {s: fit_exponent(ns, [r[s]["time_s"] for r in rows]) for s in stages} if len(rows) > 1 else {}
    per_vertex = {s: max(r[s]["peak_bytes"] / r["vertices"] for r in rows if r["vertices"] == max(ns)) for s in stages}
    lines = ["| mesh | V | param s | param peak MB | log2 E | flips | remesh L8 s | remesh peak MB | align L6 s | align peak MB | align check |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: r["vertices"]):
        p, m, a = r["param"], r["remesh"], r["align"]
        lines.append(f"| {r['mesh']} | {r['vertices']} | {p['time_s']:.1f} | {p['peak_bytes'] / 1e6:.0f} | {p['energy']:.4f} | {p['flips']} | "
                     f"{m['time_s']:.1f} | {m['peak_bytes'] / 1e6:.0f} | {a['time_s']:.1f} | {a['peak_bytes'] / 1e6:.0f} | {a['max_distance_to_original_map']:.1e} |")
    lines.append("")
    lines.append("fitted exponent of time in V: " + ", ".join(f"{s} {e:.2f}" for s, e in fits.items()))
    lines.append(f"peak bytes per input vertex at V = {max(ns)}: " + ", ".join(f"{s} {b:.0f}" for s, b in per_vertex.items()))
    lines.append(f"load average at the end: {', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    text = "\n".join(lines)
    print(text)
    (out / "scaling.md").write_text(text + "\n")
    (out / "scaling.json").write_text(json.dumps({"rows": rows, "exponents": fits, "peak_bytes_per_vertex": per_vertex,
                                                   "load_average": os.getloadavg()}, indent=1))
    if len(rows) > 1:
        ss.scatter_chart(out / "scaling_time.png", "time per stage against mesh size (log-log)",
                         {s: (ns, [r[s]["time_s"] for r in rows]) for s in stages},
                         x_label="input vertices", y_label="seconds", log_x=True, log_y=True, legend="lower-right")
        ss.scatter_chart(out / "scaling_memory.png", "peak memory per input vertex",
                         {s: (ns, [r[s]["peak_bytes"] / r["vertices"] for r in rows]) for s in stages},
                         x_label="input vertices", y_label="bytes per vertex", log_x=True, legend="upper-right")
    return 0


if __name__ == "__main__":
    sys.exit(main())
