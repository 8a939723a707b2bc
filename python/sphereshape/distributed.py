"""Collections past one core or one machine: the distance matrix cut into tiles and the per-mesh
parametrizations as one task each, on a Dask cluster (``dask.distributed``), or in-process when no
client is given.

Every tile is computed in Rust with the GIL released (:func:`sphereshape.distance_matrix`'s own
cache-blocked kernel, tile by tile), and each pair's distance is computed by exactly the same
floating-point operations whatever the tile it falls in: the matrix is bitwise identical for any
number of workers and any tile size, and equal to the in-process one. Tasks load their clouds by
path (``.npy``), so nothing large travels through the scheduler; a worker lost during the matrix
only makes Dask rerun its tiles (they are pure), with the same result.

Dask is an optional extra (``pip install .[dask]``); importing this module without it works, and
only the ``client=`` paths need it.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _sphereshape as _rs
from . import _points, _opts

__all__ = ["MAX_BLOCK", "default_block", "distance_matrix", "param_many"]

Cloud = Union[str, "os.PathLike[str]", np.ndarray]

#: The largest tile side chosen when ``block`` is not given: a task of 1,024 × 1,024 pairs of
#: 10,242-point clouds holds its 2,048 clouds twice (as loaded and as pre-shapes), about 1 GB.
MAX_BLOCK = 1024


def default_block(k: int, workers: int) -> int:
    """The tile side for ``k`` clouds on ``workers`` worker threads: the fewest tiles that give
    every worker the same work. With ``s`` strips there are ``s`` diagonal tiles (half the pairs
    of a full one) and ``s(s − 1)/2`` full ones, ``s²/2`` full tiles of work in all, so
    ``s = ⌈√(2W)⌉`` gives each of ``W`` workers about one full tile (two workers: one takes the
    full tile, the other both halves). Fewer, larger tiles read fewer files per pair (a tile of
    side ``b`` reads ``2b`` clouds for ``b²`` pairs), up to :data:`MAX_BLOCK`. Measured on a
    2-worker LocalCluster, 300 clouds: ``b = 150`` (3 tiles) took 1.41× the in-process time,
    ``b = 128`` (6 tiles, the two workers waiting on the largest) 1.86×."""
    s = max(math.ceil(math.sqrt(2 * max(workers, 1))), math.ceil(k / MAX_BLOCK), 1)
    return max(1, math.ceil(k / s))


def _load(c: Cloud) -> np.ndarray:
    if isinstance(c, np.ndarray):
        return _points(c, "cloud")
    return _points(np.load(os.fspath(c)), os.fspath(c))


def _tile(rows: Sequence[Cloud], first_row: int, cols: Sequence[Cloud], first_col: int,
          group: str, kind: str) -> np.ndarray:
    """One tile: the distances of ``rows`` (global indices from ``first_row``) against ``cols``.
    A tile on the diagonal (the same clouds both ways) computes its upper triangle only, by the
    in-process matrix function: the same bits, half the work."""
    if first_row == first_col and len(rows) == len(cols):
        return _rs.distance_matrix([_load(c) for c in rows], group, kind)
    return _rs.distance_block([_load(c) for c in rows], first_row, [_load(c) for c in cols], first_col,
                              group, kind)


def distance_matrix(
    clouds: Sequence[Cloud],
    client: Any = None,
    group: str = "o3",
    block: Optional[int] = None,
    kind: str = "riemannian",
) -> np.ndarray:
    """The ``k by k`` Kendall distance matrix of ``clouds`` (``#points by 3`` arrays or paths of
    ``.npy`` files, all in correspondence).

    Without ``client``: in-process (the Rust kernel on all cores). With a
    ``dask.distributed.Client``: the upper triangle cut into ``block × block`` tiles (default
    :func:`default_block` of the client's worker threads), one task per tile; arrays are
    scattered to the workers once, paths are loaded by the tasks. The result is bitwise identical either way.
    """
    k = len(clouds)
    if client is None:
        return _rs.distance_matrix([_load(c) for c in clouds], group, kind)
    b = default_block(k, sum(client.nthreads().values())) if block is None else int(block)
    if b < 1:
        raise ValueError(f"block must be at least 1, got {block}")
    # Arrays go to the workers once (a future per cloud); paths travel as they are.
    items: List[Any] = []
    arrays = {i: c for i, c in enumerate(clouds) if isinstance(c, np.ndarray)}
    scattered = client.scatter([_points(c, f"cloud {i}") for i, c in arrays.items()]) if arrays else []
    by_index = dict(zip(arrays, scattered))
    for i, c in enumerate(clouds):
        items.append(by_index.get(i, os.fspath(c) if not isinstance(c, np.ndarray) else c))
    starts = list(range(0, k, b))
    futures = {}
    # Full tiles first, then the diagonal ones (half the work each): the workers that finish
    # early take the small tiles, so the largest task does not come last.
    tiles = [(r0, c0) for a, r0 in enumerate(starts) for c0 in starts[a:]]
    tiles.sort(key=lambda t: t[0] == t[1])
    for r0, c0 in tiles:
        rows = items[r0:r0 + b]
        cols = items[c0:c0 + b]
        futures[(r0, c0)] = client.submit(_tile, rows, r0, cols, c0, group, kind, pure=True)
    out = np.zeros((k, k))
    for (r0, c0), f in futures.items():
        t = f.result()
        out[r0:r0 + t.shape[0], c0:c0 + t.shape[1]] = t
    # Mirror the upper triangle (keep i < j of every tile).
    upper = np.triu(out, 1)
    return upper + upper.T


def _param_one(path: str, out_dir: str, options: str) -> Dict[str, Any]:
    """Parametrizes one mesh file through the study cache of ``out_dir`` and writes its sphere."""
    from . import read_mesh, write_mesh  # noqa: F401  (imported in the worker)
    name = os.path.splitext(os.path.basename(path))[0]
    try:
        key, summary = _rs.param_cached(path, os.path.join(out_dir, "cache"), options)
        return {"path": path, "name": name, "status": "ok", "key": key, "param": json.loads(summary)}
    except Exception as e:  # the task reports the library's message instead of failing the graph
        return {"path": path, "name": name, "status": "failed", "error": str(e)}


def param_many(
    paths: Sequence[Union[str, "os.PathLike[str]"]],
    out_dir: Union[str, "os.PathLike[str]"],
    client: Any = None,
    **options: Any,
) -> List[Dict[str, Any]]:
    """Parametrizes every mesh of ``paths`` (one task per mesh with a Dask ``client``, else
    in-process one after the other), storing each map in the study cache of ``out_dir``
    (``out_dir/cache``, the cache of :func:`sphereshape.study`: a study of the same meshes and
    options into ``out_dir`` then reuses them). ``options``: those of
    :func:`sphereshape.parametrize`, except that ``remesh`` defaults to ``None`` as in the study's
    own parametrizations. Returns one dict per path, in order: ``name``, ``status``
    (``"ok"`` or ``"failed"``), ``param`` (energy, flips, cover degree, time) or ``error``.
    """
    out = os.fspath(out_dir)
    os.makedirs(out, exist_ok=True)
    # The study's parametrization options, so that the maps land under the study's cache keys:
    # the pure log² energy unless ``remesh`` is given.
    o = _opts({"remesh": None, **dict(options)})
    ps = [os.fspath(p) for p in paths]
    if client is None:
        return [_param_one(p, out, o) for p in ps]
    futures = [client.submit(_param_one, p, out, o, pure=False) for p in ps]
    return [f.result() for f in futures]
