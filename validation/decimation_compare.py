#!/usr/bin/env python3
"""Compare sphereshape's decimation with pymeshlab's (and libigl's) on the
paper meshes: output face count, two-sided Hausdorff distance and time.

Written from the libraries only, never from the Rust code.

Run from the repository root (/work/main), after `cargo build --release`:

    python validation/decimation_compare.py [--bin target/release/sphereshape]
        [--data ../shared/data] [--out validation/out] [--enforce-time]

Per mesh (default paper/bunny_hr.obj, paper/armadillo.obj) and ratio (default
0.5, 0.1, 0.01 of the input faces F):

* F_t = the even integer nearest to ratio*F (ties upwards), V_t = F_t/2 + 2
  (closed genus 0: F = 2V - 4).
* pymeshlab ``meshing_decimation_quadric_edge_collapse(targetfacenum=F_t)``
  with its defaults ("pml_default", optimal vertex placement) and with
  ``optimalplacement=False`` ("pml_subset": the surviving vertex keeps an input
  position, the closest analogue of our half-edge collapses).  Every call
  passes the full parameter set (pymeshlab parameters are sticky within a
  process, see PML_QEC_DEFAULTS).  The mesh is built from the parsed OBJ
  arrays before the clock starts; time.perf_counter() around the filter call
  only; minimum of --runs runs.
* libigl ``igl.qslim(V, F, max_m=F_t)`` when the binding has it (QEM with
  optimal placement), timed the same way, --igl-runs (1) runs (informational
  only).  ``igl.decimate`` (edge-length cost, midpoint placement) exists too
  but is not QEM and is not run.
* ours: ``BIN decimate MESH --vertices V_t -o OUT.obj --json STATS.json``;
  STATS.json must hold ``time_s`` (decimation only, no file I/O; minimum of
  --runs runs is kept), ``vertices`` and ``faces``.  The binary inherits the
  caller's environment unchanged (its own threads are allowed); this Python
  process pins OPENBLAS/OMP/MKL threads to 1.
* quality: pymeshlab ``get_hausdorff_distance`` input->result and
  result->input, sampling all vertices plus ``samplenum`` edge samples plus
  ``samplenum`` face (Monte Carlo) samples, samplenum = --sample-factor (10) x
  number of input vertices, in both directions; ``maxdist`` set to 10 x the
  input bounding-box diagonal so that no sample is discarded.  Reported: max
  of the two directions ("hausdorff") and max of the two RMS values ("rms"),
  both divided by the input's bounding-box diagonal.  Also the deterministic
  libigl ``igl.hausdorff`` (vertex-to-surface both ways: a lower bound) as a
  cross-check, and pymeshlab ``get_topological_measures`` of each result.
  The Hausdorff measurements run after all timed runs, in --jobs (2)
  processes, so they never overlap a timing.

Targets (per row): quality  H_ours <= --quality-factor (1.25) x H_pml_default
(--quality-ref chooses default / subset / both); time  t_ours <= --time-factor
(1.0) x t_pml_default (enforced only with --enforce-time); faces: our output
face count == F_t (OBJ and JSON), JSON vertices == V_t, output closed,
two-manifold, one component, genus 0.  Exit status 1 when any enforced target
fails or the binary fails, 2 on usage errors.

Writes OUT/decimation_compare.json, OUT/decimation_compare.md and our
decimated meshes and stats in OUT/decimated/.  --pymeshlab-only skips our
binary (prints the reference bar).
"""

from __future__ import annotations

import os

# Keep the reference side single-threaded so timings are comparable; the
# environment given to our binary is the caller's, captured before this.
_CALLER_ENV = dict(os.environ)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402


from stack import die, require  # noqa: E402

np, pymeshlab, scipy, scipy_spatial = require("numpy", "pymeshlab", "scipy", "scipy.spatial")
cKDTree = scipy_spatial.cKDTree

try:
    import igl  # noqa: E402
except ImportError:  # pragma: no cover
    igl = None

from objio import read_obj  # noqa: E402

DEFAULT_MESHES = ["paper/bunny_hr.obj", "paper/armadillo.obj"]

# pymeshlab keeps the last value given to a filter parameter as that
# parameter's default for the rest of the process (verified with 2025.7.post1:
# a call with optimalplacement=False makes later calls without the argument run
# without optimal placement too).  So every call passes the full parameter set.
# These are the defaults printed by
# pymeshlab.print_filter_parameter_list('meshing_decimation_quadric_edge_collapse')
# in pymeshlab 2025.7.post1 (targetfacenum is set per call).
PML_QEC_DEFAULTS = dict(
    targetperc=0.0,
    qualitythr=0.3,
    preserveboundary=False,
    boundaryweight=1.0,
    preservenormal=False,
    preservetopology=False,
    optimalplacement=True,
    planarquadric=False,
    planarweight=0.001,
    qualityweight=False,
    autoclean=True,
    selected=False,
)
DEFAULT_RATIOS = [0.5, 0.1, 0.01]


# ----------------------------------------------------------------------------
# helpers


def target_faces(ratio: float, n_faces: int) -> int:
    """Even integer nearest to ratio * n_faces (ties upwards), at least 4."""
    return max(4, 2 * int(math.floor(ratio * n_faces / 2.0 + 0.5)))


def pml_decimate(v0: np.ndarray, f0: np.ndarray, ft: int, runs: int, **overrides) -> dict:
    params = dict(PML_QEC_DEFAULTS)
    params.update(overrides)
    f32 = f0.astype(np.int32)
    times = []
    v = f = None
    for _ in range(runs):
        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=v0, face_matrix=f32))
        t0 = time.perf_counter()
        ms.meshing_decimation_quadric_edge_collapse(targetfacenum=ft, **params)
        times.append(time.perf_counter() - t0)
        m = ms.current_mesh()
        v, f = m.vertex_matrix().copy(), m.face_matrix().astype(np.int64)
    return {"time_s": min(times), "times_s": times, "V": v, "F": f, "params": dict(targetfacenum=ft, **params)}


def igl_qslim(v: np.ndarray, f: np.ndarray, ft: int, runs: int) -> dict:
    vf = np.asfortranarray(v, dtype=np.float64)
    ff = np.asfortranarray(f, dtype=np.int32)
    times = []
    out = None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = igl.qslim(vf, ff, ft)
        times.append(time.perf_counter() - t0)
    u, g = np.asarray(out[0], dtype=np.float64), np.asarray(out[1], dtype=np.int64)
    return {"time_s": min(times), "times_s": times, "V": u, "F": g}


def run_ours(binary: str, mesh: Path, vt: int, obj_out: Path, json_out: Path, runs: int) -> dict:
    times, walls, stats = [], [], None
    cmd = [binary, "decimate", str(mesh), "--vertices", str(vt), "-o", str(obj_out), "--json", str(json_out)]
    for _ in range(runs):
        for p in (obj_out, json_out):
            if p.exists():
                p.unlink()
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, env=_CALLER_ENV, capture_output=True, text=True)
        walls.append(time.perf_counter() - t0)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}:\n{proc.stderr.strip()[-2000:]}")
        if not json_out.is_file() or not obj_out.is_file():
            raise RuntimeError(f"{' '.join(cmd)} did not write {obj_out} and {json_out}")
        stats = json.loads(json_out.read_text())
        for key in ("time_s", "vertices", "faces"):
            if key not in stats:
                raise RuntimeError(f"{json_out} lacks the key '{key}' (has: {sorted(stats)})")
        times.append(float(stats["time_s"]))
    v, f = read_obj(obj_out)
    return {"time_s": min(times), "times_s": times, "wall_s": walls, "json": stats, "V": v, "F": f, "cmd": cmd}


def topology(v: np.ndarray, f: np.ndarray) -> dict:
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=v, face_matrix=f.astype(np.int32)))
    t = ms.get_topological_measures()
    keys = ("vertices_number", "faces_number", "edges_number", "boundary_edges", "connected_components_number",
            "is_mesh_two_manifold", "genus", "number_holes", "unreferenced_vertices")
    d = {k: (bool(t[k]) if k == "is_mesh_two_manifold" else int(t[k])) for k in keys}
    d["closed_genus0"] = bool(d["is_mesh_two_manifold"] and d["boundary_edges"] == 0
                              and d["connected_components_number"] == 1 and d["genus"] == 0
                              and d["unreferenced_vertices"] == 0)
    return d


def hausdorff(v0: np.ndarray, f0: np.ndarray, v1: np.ndarray, f1: np.ndarray, diag: float, samplenum: int) -> dict:
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=v0, face_matrix=f0.astype(np.int32)))  # id 0: input
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=v1, face_matrix=f1.astype(np.int32)))  # id 1: result
    common = dict(samplevert=True, sampleedge=True, samplefauxedge=False, sampleface=True, samplenum=samplenum,
                  maxdist=pymeshlab.PureValue(10.0 * diag), savesample=False)
    a = ms.get_hausdorff_distance(sampledmesh=0, targetmesh=1, **common)  # input -> result
    b = ms.get_hausdorff_distance(sampledmesh=1, targetmesh=0, **common)  # result -> input
    d = {
        "hausdorff": max(a["max"], b["max"]) / diag,
        "rms": max(a["RMS"], b["RMS"]) / diag,
        "input_to_result": {"max": a["max"] / diag, "rms": a["RMS"] / diag, "mean": a["mean"] / diag,
                            "n_samples": int(a["n_samples"])},
        "result_to_input": {"max": b["max"] / diag, "rms": b["RMS"] / diag, "mean": b["mean"] / diag,
                            "n_samples": int(b["n_samples"])},
    }
    if igl is not None and hasattr(igl, "hausdorff"):
        d["igl_vertex_hausdorff"] = float(igl.hausdorff(v0, f0, v1, f1.astype(np.int64))) / diag
    return d


def _hausdorff_job(a) -> dict:
    return hausdorff(*a)


def fmt_e(x) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.3e}"


def fmt_r(x) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.2f}"


def fmt_t(x) -> str:
    return "—" if x is None else f"{x:.3f}"


def ratio_of(a, b):
    if a is None or b is None or b == 0:
        return None
    return a / b


# ----------------------------------------------------------------------------


def main() -> int:
    ap = argparse.ArgumentParser(description="Compare sphereshape decimation with pymeshlab/libigl.",
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--bin", default="target/release/sphereshape", help="our binary (default: %(default)s)")
    ap.add_argument("--data", default="../shared/data", help="data folder (default: %(default)s)")
    ap.add_argument("--out", default="validation/out", help="output folder (default: %(default)s)")
    ap.add_argument("--meshes", nargs="+", default=DEFAULT_MESHES, help="meshes relative to --data")
    ap.add_argument("--ratios", nargs="+", type=float, default=DEFAULT_RATIOS, help="fractions of input faces")
    ap.add_argument("--runs", type=int, default=3, help="timed runs per method, minimum kept (default 3)")
    ap.add_argument("--sample-factor", type=int, default=10,
                    help="Hausdorff samplenum = factor x input vertices (default 10)")
    ap.add_argument("--quality-factor", type=float, default=1.25, help="H_ours <= factor x H_pml (default 1.25)")
    ap.add_argument("--quality-ref", choices=["default", "subset", "both"], default="default",
                    help="pymeshlab variant(s) the enforced quality target is against (default: default)")
    ap.add_argument("--time-factor", type=float, default=1.0, help="t_ours <= factor x t_pml_default (default 1)")
    ap.add_argument("--enforce-time", action="store_true", help="make time-target failures fail the exit status")
    ap.add_argument("--no-igl", action="store_true", help="skip libigl qslim")
    ap.add_argument("--igl-runs", type=int, default=1, help="timed runs of igl.qslim (informational; default 1)")
    ap.add_argument("--jobs", type=int, default=2,
                    help="processes for the Hausdorff measurements, run after all timed runs (default 2)")
    ap.add_argument("--pymeshlab-only", action="store_true", help="do not run our binary (reference figures only)")
    args = ap.parse_args()

    if args.runs < 1:
        die("--runs must be >= 1")
    data = Path(args.data)
    if not data.is_dir():
        die(f"data folder '{data}' not found (resolved: {data.resolve()}); run from the repository root "
            "or pass --data pointing at the shared mesh folder")
    mesh_paths = []
    for rel in args.meshes:
        p = data / rel
        if not p.is_file():
            die(f"mesh '{p}' not found in the data folder")
        mesh_paths.append((rel, p))

    binary = None
    if not args.pymeshlab_only:
        b = Path(args.bin)
        if b.is_file() and os.access(b, os.X_OK):
            binary = str(b.resolve())
        elif os.sep not in args.bin and shutil.which(args.bin):
            binary = shutil.which(args.bin)
        else:
            die(f"binary '{args.bin}' not found or not executable (build it with `cargo build --release`, "
                "pass --bin, or use --pymeshlab-only)")

    use_igl = igl is not None and hasattr(igl, "qslim") and not args.no_igl
    out = Path(args.out)
    dec_dir = out / "decimated"
    dec_dir.mkdir(parents=True, exist_ok=True)

    rows = []
    failures = []
    hjobs = []  # Hausdorff measurements, run after all timings (in parallel with --jobs)
    t_start = time.perf_counter()
    for rel, path in mesh_paths:
        v0, f0 = read_obj(path)
        lo, hi = v0.min(axis=0), v0.max(axis=0)
        diag = float(np.linalg.norm(hi - lo))
        samplenum = int(args.sample_factor * len(v0))
        tree = cKDTree(v0)
        stem = Path(rel).stem
        for ratio in args.ratios:
            ft = target_faces(ratio, len(f0))
            vt = ft // 2 + 2
            row = {"mesh": rel, "ratio": ratio, "input_vertices": int(len(v0)), "input_faces": int(len(f0)),
                   "bbox_diagonal": diag, "target_faces": ft, "target_vertices": vt, "samplenum": samplenum,
                   "methods": {}}
            results = {
                "pml_default": pml_decimate(v0, f0, ft, args.runs),
                "pml_subset": pml_decimate(v0, f0, ft, args.runs, optimalplacement=False),
            }
            if use_igl:
                results["igl_qslim"] = igl_qslim(v0, f0, ft, args.igl_runs)
            if binary:
                obj_out = dec_dir / f"{stem}_{ratio:g}.obj"
                json_out = dec_dir / f"{stem}_{ratio:g}.json"
                try:
                    results["ours"] = run_ours(binary, path, vt, obj_out, json_out, args.runs)
                except (RuntimeError, ValueError, json.JSONDecodeError) as exc:
                    print(f"FAIL {rel} {ratio:g}: our binary: {exc}", file=sys.stderr)
                    row["methods"]["ours"] = {"error": str(exc)}
                    failures.append(f"{rel} {ratio:g}: binary error")

            for name, r in results.items():
                entry = {"time_s": r["time_s"], "times_s": r["times_s"], "vertices": int(len(r["V"])),
                         "faces": int(len(r["F"]))}
                entry["topology"] = topology(r["V"], r["F"])
                hjobs.append((len(rows), name, (v0, f0, r["V"], r["F"], diag, samplenum)))
                if "params" in r:
                    entry["pymeshlab_params"] = r["params"]
                if name == "ours":
                    entry["wall_s"] = r["wall_s"]
                    # our stats JSON, without long arrays such as vertex_ids
                    entry["json"] = {k: (f"<list of {len(x)}>" if isinstance(x, list) and len(x) > 32 else x)
                                     for k, x in r["json"].items()}
                    entry["command"] = r["cmd"]
                    dist, _ = tree.query(r["V"])
                    entry["fraction_vertices_at_input_vertex"] = float(np.mean(dist <= 1e-6 * diag))
                row["methods"][name] = entry
            rows.append(row)
    t_timed = time.perf_counter() - t_start

    # ------------------------------------------------------------- Hausdorff
    jobs = max(1, min(args.jobs, len(hjobs)))
    if jobs > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor
        with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("fork")) as pool:
            hres = list(pool.map(_hausdorff_job, [j[2] for j in hjobs]))
    else:
        hres = [_hausdorff_job(j[2]) for j in hjobs]
    for (ri, name, _), h in zip(hjobs, hres):
        rows[ri]["methods"][name].update(h)
    t_total = time.perf_counter() - t_start

    # ---------------------------------------------------------------- checks
    qf, tf = args.quality_factor, args.time_factor
    lines_check = []
    for row in rows:
        m = row["methods"]
        ours = m.get("ours")
        tag = f"{row['mesh']} {row['ratio'] * 100:g}% (F_t={row['target_faces']})"
        checks = {}
        if ours is not None and "error" not in ours:
            for ref in ("default", "subset"):
                q = ratio_of(ours["hausdorff"], m[f"pml_{ref}"]["hausdorff"])
                checks[f"quality_vs_pml_{ref}"] = {"ratio": q, "pass": q is not None and q <= qf,
                                                   "enforced": args.quality_ref in (ref, "both")}
            tr = ratio_of(ours["time_s"], m["pml_default"]["time_s"])
            checks["time_vs_pml_default"] = {"ratio": tr, "pass": tr is not None and tr <= tf,
                                             "enforced": args.enforce_time}
            trs = ratio_of(ours["time_s"], m["pml_subset"]["time_s"])
            checks["time_vs_pml_subset"] = {"ratio": trs, "pass": trs is not None and trs <= tf, "enforced": False}
            fok = (ours["faces"] == row["target_faces"] and int(ours["json"]["faces"]) == row["target_faces"]
                   and int(ours["json"]["vertices"]) == row["target_vertices"]
                   and ours["vertices"] == row["target_vertices"])
            checks["face_count"] = {"obj_faces": ours["faces"], "json_faces": ours["json"]["faces"],
                                    "json_vertices": ours["json"]["vertices"], "pass": bool(fok), "enforced": True}
            checks["topology"] = {"pass": ours["topology"]["closed_genus0"], "enforced": True}
            for name, c in checks.items():
                # Only enforced checks can fail; a reported figure above its reference value is
                # "above", so that a log never shows FAIL for something that does not fail the run.
                if c["enforced"]:
                    status = "PASS" if c["pass"] else "FAIL"
                else:
                    status = "ok" if c["pass"] else "above"
                detail = f" {c['ratio']:.2f}x" if c.get("ratio") is not None else ""
                limit = f" (<= {qf:g}x)" if name.startswith("quality") else (
                    f" (<= {tf:g}x)" if name.startswith("time") else "")
                if name == "face_count":
                    detail = f" OBJ {c['obj_faces']}, JSON {c['json_faces']} faces / {c['json_vertices']} vertices"
                note = "" if c["enforced"] else " [reported only]"
                lines_check.append(f"{status} {tag} {name}{detail}{limit}{note}")
                if not c["pass"] and c["enforced"]:
                    failures.append(f"{tag} {name}")
        elif ours is not None:
            lines_check.append(f"FAIL {tag} binary error")
        for name in ("pml_default", "pml_subset", "igl_qslim"):
            if name in m and m[name]["faces"] != row["target_faces"]:
                lines_check.append(f"NOTE {tag} {name} produced {m[name]['faces']} faces, not {row['target_faces']}")
            if name in m and not m[name]["topology"]["closed_genus0"]:
                t = m[name]["topology"]
                lines_check.append(f"NOTE {tag} {name} result is not a closed two-manifold genus-0 mesh "
                                   f"(two-manifold={t['is_mesh_two_manifold']}, boundary edges={t['boundary_edges']}, "
                                   f"V-E+F={t['vertices_number'] - t['edges_number'] + t['faces_number']})")
        row["checks"] = checks

    # ---------------------------------------------------------------- report
    def g(row, method, key):
        e = row["methods"].get(method)
        return None if e is None or "error" in e else e.get(key)

    md = []
    md.append("# Decimation: sphereshape vs pymeshlab\n")
    md.append(f"Hausdorff and RMS are two-sided (max of both directions), divided by the input bounding-box "
              f"diagonal; pymeshlab `get_hausdorff_distance` with all vertices + samplenum edge + samplenum face "
              f"samples, samplenum = {args.sample_factor} x input vertices. Times in seconds, minimum of "
              f"{args.runs} runs (decimation only). Targets: H ours <= {qf:g} x H pymeshlab; time ours <= "
              f"{tf:g} x pymeshlab default.\n")
    md.append("| mesh | ratio | faces | H ours | H pml default | H pml subset | H ours÷default | H ours÷subset "
              "| t ours | t pml default | t pml subset | t ours÷default | t ours÷subset |")
    md.append("|" + "---|" * 13)
    for row in rows:
        md.append(
            f"| {row['mesh']} | {row['ratio'] * 100:g}% | {row['target_faces']} "
            f"| {fmt_e(g(row, 'ours', 'hausdorff'))} | {fmt_e(g(row, 'pml_default', 'hausdorff'))} "
            f"| {fmt_e(g(row, 'pml_subset', 'hausdorff'))} "
            f"| {fmt_r(ratio_of(g(row, 'ours', 'hausdorff'), g(row, 'pml_default', 'hausdorff')))} "
            f"| {fmt_r(ratio_of(g(row, 'ours', 'hausdorff'), g(row, 'pml_subset', 'hausdorff')))} "
            f"| {fmt_t(g(row, 'ours', 'time_s'))} | {fmt_t(g(row, 'pml_default', 'time_s'))} "
            f"| {fmt_t(g(row, 'pml_subset', 'time_s'))} "
            f"| {fmt_r(ratio_of(g(row, 'ours', 'time_s'), g(row, 'pml_default', 'time_s')))} "
            f"| {fmt_r(ratio_of(g(row, 'ours', 'time_s'), g(row, 'pml_subset', 'time_s')))} |")
    md.append("")
    md.append("Secondary figures: RMS (two-sided, ÷ diagonal), libigl vertex-based Hausdorff lower bound "
              "(`igl.hausdorff`, ÷ diagonal), libigl `qslim`, output faces.\n")
    md.append("| mesh | ratio | RMS ours | RMS pml default | RMS pml subset | H igl_qslim | t igl_qslim "
              "| igl.hausdorff ours | igl.hausdorff pml default | faces ours / pml default / pml subset / igl "
              "| closed genus 0 ours / pml default / pml subset / igl |")
    md.append("|" + "---|" * 11)
    for row in rows:
        def faces(mn):
            x = g(row, mn, "faces")
            return "—" if x is None else str(x)

        def topo(mn):
            x = g(row, mn, "topology")
            return "—" if x is None else ("yes" if x["closed_genus0"] else "NO")
        md.append(
            f"| {row['mesh']} | {row['ratio'] * 100:g}% | {fmt_e(g(row, 'ours', 'rms'))} "
            f"| {fmt_e(g(row, 'pml_default', 'rms'))} | {fmt_e(g(row, 'pml_subset', 'rms'))} "
            f"| {fmt_e(g(row, 'igl_qslim', 'hausdorff'))} | {fmt_t(g(row, 'igl_qslim', 'time_s'))} "
            f"| {fmt_e(g(row, 'ours', 'igl_vertex_hausdorff'))} | {fmt_e(g(row, 'pml_default', 'igl_vertex_hausdorff'))} "
            f"| {faces('ours')} / {faces('pml_default')} / {faces('pml_subset')} / {faces('igl_qslim')} "
            f"| {topo('ours')} / {topo('pml_default')} / {topo('pml_subset')} / {topo('igl_qslim')} |")
    md.append("")
    if lines_check:
        md.append("## Checks\n")
        md.extend(f"- {line}" for line in lines_check)
        md.append("")
    md_text = "\n".join(md) + "\n"

    meta = {
        "script": "validation/decimation_compare.py",
        "args": vars(args),
        "binary": binary,
        "versions": {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
                     "pymeshlab": _dist_version("pymeshlab"), "libigl": _dist_version("libigl")},
        "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count()},
        "libigl_qslim": bool(use_igl),
        "hausdorff": "pymeshlab get_hausdorff_distance both ways, samplevert+sampleedge+sampleface, "
                     "samplenum = sample_factor x input vertices, maxdist = 10 x diag; values / input bbox diagonal",
        "elapsed_s": t_total,
        "elapsed_decimation_phase_s": t_timed,
        "failures": failures,
    }
    (out / "decimation_compare.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1) + "\n")
    (out / "decimation_compare.md").write_text(md_text)
    print(md_text)
    print(f"wrote {out / 'decimation_compare.json'} and {out / 'decimation_compare.md'} "
          f"({meta['elapsed_s']:.1f} s)")
    if failures:
        print(f"{len(failures)} enforced check(s) failed:", file=sys.stderr)
        for f in failures:
            print(f"  {f}", file=sys.stderr)
        return 1
    return 0


def _dist_version(name: str) -> str | None:
    try:
        from importlib.metadata import version
        return version(name)
    except Exception:  # noqa: BLE001
        return None


if __name__ == "__main__":
    sys.exit(main())
