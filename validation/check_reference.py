#!/usr/bin/env python3
"""Reference mesh statistics for every test mesh, computed with trimesh (and
pymeshlab as an independent cross-check), for the Rust tests to compare with.

Written from the libraries and textbook formulas only, never from the Rust code.

Run from the repository root (/work/main):

    python validation/check_reference.py [--data ../shared/data] [--out validation/out]

Meshes: every ``*.obj`` under ``--data`` (sorted by relative POSIX path), then
the closed genus-0 bunny shipped in the pymeshlab wheel
(``<pymeshlab>/tests/sample_meshes/bunny.obj``, 28088 vertices), listed under the
name ``pymeshlab:tests/sample_meshes/bunny.obj``.

Outputs (in ``--out``):
  check_reference.npy           float64 array, shape (n_meshes, len(COLUMNS))
  check_reference_columns.json  the COLUMNS list below (column order)
  check_reference_meshes.json   list of mesh names in row order: paths relative
                                to the data folder (e.g. "fixtures/spot_keenan.obj"),
                                plus "pymeshlab:tests/sample_meshes/bunny.obj"

Column contract (index: name -- meaning).  Booleans are 0.0 / 1.0, "undefined"
is NaN.  Vertex and face order are those of the file (trimesh ``process=False``;
the script checks this against its own parse of the ``v``/``f`` lines).

   0 n_vertices            number of ``v`` lines (all vertices, referenced or not)
   1 n_faces               number of triangles
   2 n_edges               unique undirected edges (trimesh ``edges_unique``)
   3 euler                 trimesh ``euler_number`` = referenced V - E + F
   4 watertight            trimesh ``is_watertight``: every directed-sorted edge
                           occurs in exactly 2 faces (no vertex-manifold check)
   5 winding_consistent    trimesh ``is_winding_consistent``: every edge shared by
                           exactly 2 faces is traversed in opposite directions
                           (edges with 1 or >2 faces are ignored)
   6 is_volume             trimesh ``is_volume``: watertight and consistent and
                           finite centre of mass and volume > 0
   7 area                  total surface area
   8 volume                trimesh ``volume`` (signed divergence-theorem volume;
                           only meaningful when watertight)
   9 bbox_min_x   10 bbox_min_y   11 bbox_min_z   (over all vertices)
  12 bbox_max_x   13 bbox_max_y   14 bbox_max_z
  15 n_components          face-connected components (faces linked through shared
                           edges: trimesh.graph.connected_components on
                           ``face_adjacency``)
  16 n_boundary_edges      unique edges used by exactly 1 face
  17 n_nonmanifold_edges   unique edges used by more than 2 faces
  18 n_boundary_loops      connected components of the boundary-edge graph
  19 n_unreferenced_vertices  vertices used by no face
  20 genus                 (2 - euler - n_boundary_loops) / 2, defined only for a
                           single component, consistently oriented, without
                           non-manifold edges or unreferenced vertices; NaN
                           otherwise (for a closed surface: (2 - chi) / 2)
  21 pml_genus             pymeshlab ``get_topological_measures()['genus']``
                           (NaN unless pymeshlab says two-manifold)
  22 pml_two_manifold      pymeshlab ``is_mesh_two_manifold`` (edges and vertices)
  23 pml_holes             pymeshlab ``number_holes`` (boundary loops)

New columns may only ever be appended; the Rust side should look columns up by
name in check_reference_columns.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

COLUMNS = [
    "n_vertices",
    "n_faces",
    "n_edges",
    "euler",
    "watertight",
    "winding_consistent",
    "is_volume",
    "area",
    "volume",
    "bbox_min_x",
    "bbox_min_y",
    "bbox_min_z",
    "bbox_max_x",
    "bbox_max_y",
    "bbox_max_z",
    "n_components",
    "n_boundary_edges",
    "n_nonmanifold_edges",
    "n_boundary_loops",
    "n_unreferenced_vertices",
    "genus",
    "pml_genus",
    "pml_two_manifold",
    "pml_holes",
]

PYMESHLAB_BUNNY_NAME = "pymeshlab:tests/sample_meshes/bunny.obj"


from stack import die, require  # noqa: E402

np, pymeshlab, trimesh = require("numpy", "pymeshlab", "trimesh")

import objio  # noqa: E402


def pymeshlab_bunny_path() -> Path:
    p = Path(pymeshlab.__file__).resolve().parent / "tests" / "sample_meshes" / "bunny.obj"
    if not p.is_file():
        die(f"pymeshlab sample bunny not found at {p}")
    return p


def load_mesh(path: Path) -> trimesh.Trimesh:
    m = trimesh.load(str(path), process=False, force="mesh", maintain_order=True)
    try:
        v, f = objio.read_obj(path)
    except objio.ObjError as exc:
        die(str(exc))
    if m.vertices.shape != v.shape or not np.array_equal(np.asarray(m.vertices), v) or not np.array_equal(
        np.asarray(m.faces, dtype=np.int64), f
    ):
        die(f"{path}: trimesh (process=False) did not keep the file's vertex/face order")
    return m


def stats(path: Path) -> list[float]:
    m = load_mesh(path)
    nan = float("nan")
    nv, nf = len(m.vertices), len(m.faces)

    # per unique edge: number of incident faces
    counts = np.bincount(m.edges_unique_inverse, minlength=len(m.edges_unique))
    boundary = m.edges_unique[counts == 1]
    n_boundary = int(len(boundary))
    n_nonmanifold = int((counts > 2).sum())
    if n_boundary:
        loops = trimesh.graph.connected_components(boundary, min_len=1)
        n_loops = len(loops)
    else:
        n_loops = 0
    n_unref = int(nv - m.referenced_vertices.sum())

    comps = trimesh.graph.connected_components(m.face_adjacency, nodes=np.arange(nf), min_len=1)
    n_comp = len(comps)

    euler = int(m.euler_number)
    winding = bool(m.is_winding_consistent)
    genus = nan
    if n_comp == 1 and winding and n_nonmanifold == 0 and n_unref == 0:
        g2 = 2 - euler - n_loops
        if g2 >= 0 and g2 % 2 == 0:
            genus = g2 / 2

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    if ms.current_mesh().vertex_number() != nv or ms.current_mesh().face_number() != nf:
        print(f"warning: pymeshlab loaded {path} with different counts", file=sys.stderr)
    topo = ms.get_topological_measures()
    pml_manifold = bool(topo["is_mesh_two_manifold"])
    pml_genus = float(topo["genus"]) if pml_manifold else nan
    pml_holes = float(topo["number_holes"]) if pml_manifold else nan

    lo, hi = m.vertices.min(axis=0), m.vertices.max(axis=0)
    row = [
        nv,
        nf,
        len(m.edges_unique),
        euler,
        float(m.is_watertight),
        float(winding),
        float(m.is_volume),
        float(m.area),
        float(m.volume),
        *map(float, lo),
        *map(float, hi),
        n_comp,
        n_boundary,
        n_nonmanifold,
        n_loops,
        n_unref,
        genus,
        pml_genus,
        float(pml_manifold),
        pml_holes,
    ]
    assert len(row) == len(COLUMNS)
    if not (np.isnan(genus) and np.isnan(pml_genus)) and genus != pml_genus:
        print(f"warning: {path}: trimesh-derived genus {genus} != pymeshlab genus {pml_genus}", file=sys.stderr)
    return [float(x) for x in row]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default="../shared/data", help="data folder (default: ../shared/data)")
    ap.add_argument("--out", default="validation/out", help="output folder (default: validation/out)")
    args = ap.parse_args()

    data = Path(args.data)
    if not data.is_dir():
        die(f"data folder '{data}' not found (resolved: {data.resolve()}); run from the repository root "
            "or pass --data pointing at the shared mesh folder")
    objs = sorted(p.relative_to(data).as_posix() for p in data.rglob("*.obj"))
    if not objs:
        die(f"no .obj files under {data}")

    names = objs + [PYMESHLAB_BUNNY_NAME]
    paths = [data / o for o in objs] + [pymeshlab_bunny_path()]

    rows = []
    for name, path in zip(names, paths):
        rows.append(stats(path))
    arr = np.asarray(rows, dtype=np.float64)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    np.save(out / "check_reference.npy", arr)
    (out / "check_reference_columns.json").write_text(json.dumps(COLUMNS, indent=1) + "\n")
    (out / "check_reference_meshes.json").write_text(json.dumps(names, indent=1) + "\n")

    # short human-readable summary
    c = {n: i for i, n in enumerate(COLUMNS)}
    hdr = f"{'mesh':48s} {'V':>7s} {'F':>7s} {'chi':>4s} {'wt':>2s} {'wc':>2s} {'vol':>3s} {'cc':>3s} {'bnd':>4s} {'g':>4s} {'pml_g':>5s}"
    print(hdr)
    for name, r in zip(names, arr):
        def fmt(x):
            return "nan" if np.isnan(x) else f"{x:g}"
        print(f"{name:48s} {int(r[c['n_vertices']]):7d} {int(r[c['n_faces']]):7d} {int(r[c['euler']]):4d} "
              f"{int(r[c['watertight']]):2d} {int(r[c['winding_consistent']]):2d} {int(r[c['is_volume']]):3d} "
              f"{int(r[c['n_components']]):3d} {int(r[c['n_boundary_edges']]):4d} {fmt(r[c['genus']]):>4s} "
              f"{fmt(r[c['pml_genus']]):>5s}")
    print(f"wrote {out / 'check_reference.npy'} {arr.shape}, columns and mesh list beside it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
