"""Wavefront OBJ reading and writing for the validation scripts (one reader for all of them).

Written from the OBJ format description (Wavefront Technologies, "Object Files (.obj)",
Advanced Visualizer manual, appendix B1), not from the Rust reader:

- ``v x y z [w]``: a geometric vertex; only x, y, z are used (``w`` and the vertex colours some
  exporters append are ignored).  Vertex ``i`` (1-based) is the i-th ``v`` statement.
- ``f v1 v2 v3 ...``: a face; each corner is ``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn``.  Only
  ``v`` is used; a negative index is relative (``-1`` is the last vertex defined before the
  statement), 0 is invalid, and positive indices may refer to vertices defined later.
- ``#`` starts a comment; texture coordinates, normals, groups, materials, smoothing groups and
  free-form statements carry no surface geometry and are skipped.

Faces with more than 3 corners are an error unless ``triangulate=True`` (fan ``v1 vi vi+1``),
since every mesh this project writes or reads is a triangle mesh.  Errors are ``ObjError``
(a ``ValueError``) naming the file and the 1-based line.
"""

from __future__ import annotations

import math
import os

import numpy as np

__all__ = ["ObjError", "read_obj", "write_obj"]

# Statements without surface geometry (vertex data other than positions, grouping, display
# attributes, free-form curves and surfaces).
_SKIPPED = {
    "vt", "vn", "vp", "o", "g", "s", "mg", "usemtl", "mtllib", "l", "p", "cstype", "deg",
    "bmat", "step", "curv", "curv2", "surf", "parm", "trim", "hole", "scrv", "sp", "end",
    "con", "bevel", "c_interp", "d_interp", "lod", "shadow_obj", "trace_obj", "maplib",
    "usemap", "ctech", "stech", "call", "csh",
}


class ObjError(ValueError):
    """A malformed OBJ file: the message names the file and, where it helps, the line."""


def read_obj(path, triangulate: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (#V, 3) float64 in file order and faces (#F, 3) int64, 0-based, in file order.

    Coordinates go through ``float()``, so a file written with full precision (``repr``)
    round-trips bit for bit.  Raises ``ObjError`` on a malformed statement, an index out of
    range, a non-finite coordinate, a polygon (unless ``triangulate``) or a file without faces.
    """
    path = os.fspath(path)
    try:
        with open(path, "r", encoding="utf-8", errors="strict") as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise ObjError(f"{path}: cannot read: {exc}") from exc
    verts: list[tuple[float, float, float]] = []
    faces: list[tuple[int, int, int]] = []
    # (line, resolved 0-based index) of references to vertices not yet defined.
    forward: list[tuple[int, int]] = []
    for lineno, line in enumerate(text.splitlines(), 1):
        parts = line.split("#", 1)[0].split()
        if not parts:
            continue
        tag = parts[0]
        if tag == "v":
            if len(parts) < 4:
                raise ObjError(f"{path}:{lineno}: vertex with {len(parts) - 1} coordinates, 3 needed")
            try:
                p = (float(parts[1]), float(parts[2]), float(parts[3]))
            except ValueError as exc:
                raise ObjError(f"{path}:{lineno}: cannot parse vertex {line.strip()!r}") from exc
            if not all(math.isfinite(c) for c in p):
                raise ObjError(f"{path}:{lineno}: non-finite coordinate in {line.strip()!r}")
            verts.append(p)
        elif tag == "f":
            corners = []
            for tok in parts[1:]:
                fields = tok.split("/")
                try:
                    i = int(fields[0])
                except ValueError as exc:
                    raise ObjError(f"{path}:{lineno}: cannot parse face corner {tok!r}") from exc
                if len(fields) > 3:
                    raise ObjError(f"{path}:{lineno}: cannot parse face corner {tok!r}")
                if i == 0:
                    raise ObjError(f"{path}:{lineno}: vertex index 0 (OBJ indices start at 1)")
                if i < 0:
                    r = len(verts) + i
                    if r < 0:
                        raise ObjError(
                            f"{path}:{lineno}: relative index {i} with {len(verts)} vertices defined"
                        )
                else:
                    r = i - 1
                    if r >= len(verts):
                        forward.append((lineno, r))
                corners.append(r)
            if len(corners) < 3:
                raise ObjError(f"{path}:{lineno}: face with {len(corners)} corners, 3 needed")
            if len(corners) > 3 and not triangulate:
                raise ObjError(f"{path}:{lineno}: polygon with {len(corners)} corners (triangles expected)")
            for k in range(1, len(corners) - 1):
                faces.append((corners[0], corners[k], corners[k + 1]))
        elif tag not in _SKIPPED:
            raise ObjError(f"{path}:{lineno}: unknown OBJ statement {tag!r}")
    for lineno, r in forward:
        if r >= len(verts):
            raise ObjError(f"{path}:{lineno}: face refers to vertex {r + 1}, the file has {len(verts)}")
    if not faces:
        raise ObjError(f"{path}: no faces")
    return np.array(verts, dtype=np.float64).reshape(-1, 3), np.array(faces, dtype=np.int64).reshape(-1, 3)


def write_obj(path, V: np.ndarray, F: np.ndarray) -> None:
    """Writes vertices (#V, 3) and 0-based triangles (#F, 3): each coordinate as ``repr`` (the
    shortest decimal that parses back to the same float64), faces 1-based."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"write_obj: expected (n, 3) arrays, got {V.shape} and {F.shape}")
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in V.tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in F.tolist()]
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
