"""sphereshape: shape analysis of closed genus-zero surfaces, from Python.

A thin layer over the Rust library of the same name (the same functions, the same defaults, the
same results bit for bit as the ``sphereshape`` command line): numpy arrays in and out, vertex
positions ``V`` as ``#V by 3`` float64 and faces ``F`` as ``#F by 3`` int64 (float32, int32 and
non-contiguous inputs are accepted and converted), statistics as dicts with the command line's
JSON keys (the same report of the library serialized: the keys naming input and output files,
``input``, ``output``, ``a``, ``b``, ``path``, ..., are ``None`` for arrays). Every computation releases the GIL, so other Python threads run meanwhile; the Rust
side parallelizes with its own thread pool and gives the same results on any number of threads.

Stages (see docs/python.md for a tour and docs/pipeline.md for the methods):

- ``read_mesh``, ``write_mesh``, ``check``: mesh files (OBJ, PLY, OFF, STL) and diagnosis.
- ``decimate``: progressive decimation by quadric-ordered half-edge collapses (Hoppe 1996;
  Garland & Heckbert 1997).
- ``parametrize``: bijective spherical parametrization minimizing the symmetric log² energy with
  exponential-map flattening (Mio, Bowers et al., "Parametrization, alignment and shape of
  spherical surfaces"), coarse to fine as in Praun & Hoppe, "Spherical parametrization and
  remeshing" (SIGGRAPH 2003).
- ``icosphere``, ``remesh``: the common spherical triangulation K and remeshing over it.
- ``align``: rotation of one parametrization onto another by their normal fields (Mio, Bowers
  et al., sections 3-4).
- ``distance``, ``distance_matrix``, ``distance_block``, ``mean``, ``geodesic``, ``pca``:
  Kendall's shape space (Kendall 1984; Dryden & Mardia 1998); ``metric="srnf"``/``"h2"``
  for the elastic metrics.
- ``srnf``, ``srnf_distance``, ``h2_norm2``, ``path_energy``, ``path_energy_gradient``,
  ``h2_geodesic``: square-root normal fields (Jermyn et al., ECCV 2012) and the H² elastic
  metric (Hartman et al., IJCV 2023), docs/elastic.md.
- ``chain``, ``ablate``, ``load_shapes``, ``k_level``, ``rotation_recovery``: the pipeline.
- ``render``, ``write_png``, ``bar_chart``, ``scatter_chart``: pictures without matplotlib.
- ``study``, ``defaults``: a whole collection with its report; every stage's default options.
- ``sphereshape.distributed``: the distance matrix in tiles and the parametrizations as tasks on
  a Dask cluster (imported on first use, so ``import sphereshape`` does not import Dask).

Errors are :class:`SphereshapeError` (a ``ValueError``) for bad input, :class:`MeshFileError`
(an ``OSError``) for files that cannot be read or written, and the built-in ``OSError``
subclasses (``FileNotFoundError``, ...) for the operating system's errors.
"""

from __future__ import annotations

import json
import os
from typing import TYPE_CHECKING, Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike

from . import _sphereshape as _rs
from ._sphereshape import MeshFileError, SphereshapeError, __version__

__all__ = [
    "SphereshapeError",
    "MeshFileError",
    "__version__",
    "read_mesh",
    "write_mesh",
    "check",
    "decimate",
    "icosphere",
    "parametrize",
    "vertex_distortion",
    "remesh",
    "remesh_surface",
    "align",
    "register",
    "register_group",
    "distance",
    "distance_matrix",
    "permanova",
    "nearest_neighbour",
    "distance_block",
    "mean",
    "geodesic",
    "pca",
    "srnf",
    "srnf_distance",
    "h2_norm2",
    "path_energy",
    "path_energy_gradient",
    "h2_geodesic",
    "srnf_reparametrize",
    "srnf_step_objective",
    "chain",
    "ablate",
    "load_shapes",
    "k_level",
    "rotation_recovery",
    "render",
    "write_png",
    "bar_chart",
    "scatter_chart",
    "defaults",
    "study",
    "two_sample_tests",
    "vertex_tests",
    "procrustes_coordinates",
    "tfce",
    "bh_qvalues",
    "linear_model",
    "adonis",
    "model_quality",
]

Mesh = Tuple[np.ndarray, np.ndarray]
#: H² coefficients: a preset name, the six numbers (a0, a1, b1, c1, d1, a2), or a dict of any of
#: those six names (the others from the default preset), as the library reads them from JSON.
Coefficients = Union[str, Sequence[float], Dict[str, float]]


def _coefficients(c: Coefficients) -> str:
    """A preset name as is, six numbers as ``"a0,a1,b1,c1,d1,a2"`` at full precision."""
    if isinstance(c, str):
        return c
    try:
        xs = [float(x) for x in c]
    except (TypeError, ValueError):
        raise SphereshapeError(f"coefficients must be a preset name or six numbers, got {c!r}") from None
    return ",".join(repr(x) for x in xs)


def _coefficients_json(c: Any) -> Any:
    """The coefficients as the library reads them from JSON: a preset name (or the text
    ``"a0,a1,b1,c1,d1,a2"``) as is, a dict of the six names as is, six numbers as a list."""
    if c is _UNSET or isinstance(c, (str, dict)):
        return c
    try:
        return [float(x) for x in c]
    except (TypeError, ValueError):
        raise SphereshapeError(f"coefficients must be a preset name or six numbers, got {c!r}") from None


def _geodesic_options(**kw: Any) -> Dict[str, Any]:
    """The H² geodesic options given (the library's ``GeodesicOptions``; the ones left
    ``_UNSET`` take the library's defaults, ``sphereshape.defaults()["h2_geodesic"]``)."""
    if "coefficients" in kw:
        kw["coefficients"] = _coefficients_json(kw["coefficients"])
    return {k: v for k, v in kw.items() if v is not _UNSET}


def _path(a: ArrayLike) -> np.ndarray:
    """``a`` as a C-contiguous float64 ``T by #V by 3`` array, or a SphereshapeError."""
    x = np.asarray(a)
    if x.ndim != 3 or x.shape[2] != 3:
        raise SphereshapeError(f"path must be T by #V by 3, got shape {x.shape}")
    return np.ascontiguousarray(x, dtype=np.float64)


def _points(a: ArrayLike, name: str) -> np.ndarray:
    """``a`` as a C-contiguous float64 ``#points by 3`` array, or a SphereshapeError."""
    try:
        x = np.asarray(a)
    except Exception as e:  # e.g. ragged nested lists
        raise SphereshapeError(f"{name}: not an array ({e})") from None
    if x.ndim != 2 or x.shape[1] != 3:
        raise SphereshapeError(f"{name} must be #points by 3, got shape {x.shape}")
    if not (np.issubdtype(x.dtype, np.floating) or np.issubdtype(x.dtype, np.integer)):
        raise SphereshapeError(f"{name} must be numeric, got dtype {x.dtype}")
    return np.ascontiguousarray(x, dtype=np.float64)


def _faces(a: ArrayLike, name: str) -> np.ndarray:
    """``a`` as a C-contiguous int64 ``#faces by 3`` array, or a SphereshapeError."""
    try:
        f = np.asarray(a)
    except Exception as e:
        raise SphereshapeError(f"{name}: not an array ({e})") from None
    if f.ndim != 2 or f.shape[1] != 3:
        raise SphereshapeError(f"{name} must be #faces by 3, got shape {f.shape}")
    if not np.issubdtype(f.dtype, np.integer):
        raise SphereshapeError(f"{name} must hold integer vertex indices, got dtype {f.dtype}")
    return np.ascontiguousarray(f, dtype=np.int64)


def _opts(d: Dict[str, Any]) -> str:
    return json.dumps({k: v for k, v in d.items() if v is not _UNSET}, allow_nan=False)


# A keyword left at `_UNSET` takes the library's default (see `defaults()`): its type stands for
# every parameter's type, so that the annotations stay those of the values a caller passes
# (`Any` as a base class is what type checkers read; at runtime it is a plain object, as Python
# before 3.11 cannot subclass `Any`).
if TYPE_CHECKING:
    _Default = Any
else:
    _Default = object


class _Unset(_Default):
    def __repr__(self) -> str:
        return "<library default>"


_UNSET: Any = _Unset()


def read_mesh(path: Union[str, "os.PathLike[str]"]) -> Mesh:
    """Reads a mesh file (OBJ, PLY ascii/binary, OFF, STL ascii/binary; by extension).

    Returns ``(V, F)``: ``V`` ``#V by 3`` float64 in file order, ``F`` ``#F by 3`` int64
    (0-based; polygons fan-triangulated; STL corners with equal coordinates merged).
    Raises ``FileNotFoundError`` for a missing file, :class:`MeshFileError` for a malformed one
    (with the line for text formats).
    """
    return _rs.read_mesh(str(path))


def write_mesh(path: Union[str, "os.PathLike[str]"], V: ArrayLike, F: ArrayLike) -> None:
    """Writes a mesh atomically (temporary file, then rename): OBJ (round-trip-exact numbers),
    PLY (binary doubles) or OFF, by extension."""
    _rs.write_mesh(str(path), _points(V, "V"), _faces(F, "F"))


def check(V: ArrayLike, F: ArrayLike) -> Dict[str, Any]:
    """Diagnoses a mesh: the report of ``sphereshape check`` as a dict.

    Keys: ``path`` (``None``), ``valid`` (a closed, connected, consistently oriented genus-0 2-manifold without
    degenerate or duplicate faces), ``vertices``, ``edges``, ``faces``,
    ``euler_characteristic``, ``genus``, ``components``, ``boundary_edges``,
    ``non_manifold_edges``, ``non_manifold_vertices``, ``consistently_oriented``,
    ``degenerate_faces``, ``duplicate_faces``, ``unreferenced_vertices``, ``area``, ``volume``,
    ``bbox_min``, ``bbox_max``, ``problems``, ``warnings`` (element indices 0-based).
    """
    return json.loads(_rs.check(_points(V, "V"), _faces(F, "F")))


def decimate(V: ArrayLike, F: ArrayLike, vertices: int = 4) -> Tuple[np.ndarray, np.ndarray, Dict[str, Any]]:
    """Progressive decimation to ``vertices`` vertices (default 4: the tetrahedron) by greedy
    half-edge collapses ordered by the quadric error (Garland & Heckbert 1997), the survivor
    keeping its input position.

    Returns ``(V_level, F_level, stats)``; ``stats["vertex_ids"]`` maps each output vertex to its
    input index (the output's vertices are a subset of the input's, bitwise equal positions).
    """
    (v, f), stats = _rs.decimate(_points(V, "V"), _faces(F, "F"), int(vertices))
    return v, f, json.loads(stats)


def icosphere(level: int) -> Mesh:
    """The unit icosphere K of ``level`` (0..8): ``10·4^L + 2`` vertices in a fixed order (the 12
    icosahedron vertices, then one midpoint per edge per level; each level is a prefix of the
    next), ``20·4^L`` faces oriented outward."""
    return _rs.icosphere(int(level))


def parametrize(
    V: ArrayLike,
    F: ArrayLike,
    energy: str = "log2",
    flatten: str = "exp",
    max_anisotropy: Optional[float] = 50.0,
    seed: int = 0,
    init: Optional[ArrayLike] = None,
    **options: Any,
) -> Tuple[np.ndarray, Dict[str, Any]]:
    """Bijective spherical parametrization of a closed, outward-oriented genus-0 surface.

    Minimizes ``energy`` (default ``"log2"``: ln²σ1 + ln²σ2 of each triangle's Jacobian, the
    symmetric energy of Mio, Bowers et al., "Parametrization, alignment and shape of spherical
    surfaces", section 2; also ``"stretch"`` (Praun & Hoppe 2003), ``"stretch6"``,
    ``"symmetric_dirichlet"``, ``"conformal"``), area-weighted over the surface, with spherical
    triangles flattened by ``flatten`` (``"exp"``: the exponential map at the vertex of the two
    longest arcs; ``"chord"``: the planar triangle through the three points), coarse to fine
    (Praun & Hoppe, "Spherical parametrization and remeshing", SIGGRAPH 2003): decimation to a
    tetrahedron, then the vertex splits replayed with flip-free Newton relaxation. The sliver
    guard penalizes triangles whose anisotropy Γ/γ = σ1/σ2 exceeds ``max_anisotropy`` (``None``:
    the pure energy). ``seed`` rotates the base tetrahedron (0: canonical).

    ``init``: an existing bijective map of this mesh (``#V by 3`` unit points) refined by the
    finest-level solver instead of the coarse-to-fine schedule.

    Other ``options`` (names and defaults of the Rust ``ParamOptions``, see :func:`defaults`):
    ``guard_weight`` (1000), ``growth`` (1.5), ``level_sweeps`` (8), ``final_sweeps`` (100),
    ``final_solver`` ("projected_newton"), ``newton_rounds`` (8), ``tol`` (1e-4), ``local_passes`` (2), ``polish_rounds`` (10),
    ``over_relaxation`` (1.6), ``stretch6_weight`` (1/3), ``lbfgs_warmup_sweeps``,
    ``lbfgs_iterations``, ``remesh`` (default ``None``: the pure energy, whose maps of
    different poses correspond; a dict adds the remesh-aware terms, ``{}`` with their defaults
    ``{"feature_weight": 0.06, "sliver_weight": 0.4, "sliver_knee": 8.0, "sliver_epsilon":
    0.005}``, missing keys taking these values, the map :func:`remesh_surface` makes; see
    docs/parametrization-quality.md).

    Returns ``(S, stats)``: ``S`` ``#V by 3`` unit sphere points in the input's vertex order
    (every spherical triangle positively oriented by the exact predicate, cover degree 1), and
    the stats of ``sphereshape param`` (``energy``, ``flips``, ``cover_degree``, ``energies``,
    ``l2_efficiency``, ``max_anisotropy``, ``levels``, ``phases``, ``time_notes``, ``time_s``,
    ``options``, ...). Raises :class:`SphereshapeError` for a surface that is not closed genus
    0 (e.g. "genus 1") or an option out of range.
    """
    o = dict(options)
    o.update(energy=energy, flatten=flatten, max_anisotropy=max_anisotropy, seed=int(seed))
    s, stats = _rs.parametrize(
        _points(V, "V"), _faces(F, "F"), _opts(o), None if init is None else _points(init, "init")
    )
    return s, json.loads(stats)


def vertex_distortion(V: ArrayLike, F: ArrayLike, S: ArrayLike) -> Dict[str, np.ndarray]:
    """The per-vertex distortion of the sphere map ``S`` (``#V by 3``, unit points) of the
    surface ``(V, F)``, as ``sphereshape param --values`` writes it: a dict of ``#V`` arrays
    ``log2_energy`` (ln²σ1 + ln²σ2), ``angle_distortion`` ((σ1/σ2 + σ2/σ1)/2, 1 when conformal)
    and ``log_area_ratio`` (ln σ1σ2, > 0 where the map enlarges), each the area-weighted mean of
    the vertex's faces (σ1 ≥ σ2 the singular values of a face's surface → sphere Jacobian, the
    surface scaled to area 4π, exponential-map flattening). Any map may be measured, e.g.
    FreeSurfer's sphere; ``S`` off the unit sphere by more than 1e-6 raises ``ValueError``."""
    a, b, c = _rs.vertex_distortion(_points(V, "V"), _faces(F, "F"), _points(S, "S"))
    return {"log2_energy": a, "angle_distortion": b, "log_area_ratio": c}


def remesh(
    V: ArrayLike,
    F: ArrayLike,
    S: ArrayLike,
    level: int,
    normal_source: str = "vertex",
    quality: bool = True,
) -> Tuple[np.ndarray, Dict[str, Any]]:
    """Remeshes a parametrized surface over the icosphere K of ``level``.

    For every vertex v of K, the spherical triangle (a, b, c) of the parametrization ``S``
    containing v is found (exact orientation tests), and the surface is interpolated with the
    barycentric coordinates of the central projection of v onto that triangle's chord plane.

    Returns ``(P, stats)``: ``P`` ``#K by 3`` (K's vertex order; K's faces are
    ``icosphere(level)[1]``), and the stats of ``sphereshape remesh`` plus ``stats["normals"]``,
    the ``#K by 3`` unit surface normals at ``P`` (``normal_source`` ``"vertex"``: interpolated
    vertex normals; ``"face"``: the containing face's normal). With ``quality``, the stats hold
    the Hausdorff and RMS distances to the input (``hausdorff_rel``, ``rms_rel``, relative to
    the bounding-box diagonal), the triangle quality and ``warnings`` for a poor remesh.
    """
    p, n, stats = _rs.remesh(
        _points(V, "V"), _faces(F, "F"), _points(S, "S"), int(level), normal_source, bool(quality)
    )
    st = json.loads(stats)
    st["normals"] = n
    return p, st


def _pairwise(
    run: Callable[..., Tuple[np.ndarray, str]],
    VA: ArrayLike,
    FA: ArrayLike,
    SA: ArrayLike,
    VB: ArrayLike,
    FB: ArrayLike,
    SB: ArrayLike,
    options: Dict[str, Any],
    ground_truth: bool,
) -> Tuple[np.ndarray, Dict[str, Any]]:
    """Runs the binding's pairwise stage ``run`` (``_rs.align``, ``_rs.register``) on A and B
    (arrays checked and converted) with ``options``; returns B's new sphere points and the
    parsed stats."""
    sb, stats = run(
        _points(VA, "VA"), _faces(FA, "FA"), _points(SA, "SA"),
        _points(VB, "VB"), _faces(FB, "FB"), _points(SB, "SB"),
        _opts(options), bool(ground_truth),
    )
    return sb, json.loads(stats)


def remesh_surface(
    V: ArrayLike,
    F: ArrayLike,
    level: int = 6,
    normals: str = "vertex",
    quality: bool = True,
    param: Optional[Dict[str, Any]] = None,
) -> Tuple[np.ndarray, np.ndarray, Dict[str, Any]]:
    """Remeshes one surface over the icosphere K of ``level`` through a map made for remeshing
    (the Rust ``pipeline::remesh_surface``; ``sphereshape remesh MESH --level L`` without a
    sphere): :func:`parametrize` with the remesh-aware terms (a curvature-weighted stretch and a
    price on the predicted share of remesh slivers), then :func:`remesh` of that map. Its
    remeshes have fewer slivers and a smaller Hausdorff distance than those of
    :func:`parametrize`'s default map, which is made for correspondence (its maps of two poses
    correspond; see docs/parametrization-quality.md).

    ``param``: options of :func:`parametrize` read over the remeshing defaults (``{"seed": 1}``
    keeps the remesh-aware terms, ``{"remesh": None}`` drops them, ``{"remesh":
    {"sliver_weight": 0.6}}`` changes one weight). ``normals``: ``"vertex"`` or ``"face"``.

    Returns ``(P, S, stats)``: ``P`` ``#K by 3`` in K's vertex order (K's faces are
    ``icosphere(level)[1]``), ``S`` the map made (``#V by 3`` unit points, bijective), and the
    stats of ``sphereshape remesh`` without a sphere: the remesh's keys, ``parametrization``
    (the stats of :func:`parametrize`) and ``stats["normals"]`` (``#K by 3``).
    """
    o: Dict[str, Any] = {"level": int(level), "normals": normals, "quality": bool(quality)}
    if param is not None:
        o["param"] = dict(param)
    p, n, sphere, stats = _rs.remesh_surface(_points(V, "V"), _faces(F, "F"), _opts(o))
    st = json.loads(stats)
    st["normals"] = n
    return p, sphere, st


def align(
    VA: ArrayLike,
    FA: ArrayLike,
    SA: ArrayLike,
    VB: ArrayLike,
    FB: ArrayLike,
    SB: ArrayLike,
    level: int = 5,
    ground_truth: bool = False,
    **options: Any,
) -> Tuple[np.ndarray, Dict[str, Any]]:
    """Aligns B's parametrization to A's by a rotation R̂ of the sphere matching their normal
    fields (Mio, Bowers et al., sections 3-4): H(R) = Σ_v ‖N_A(v) − U_R N_B(Rᵀv)‖² over the
    vertices v of K (level ``level``), with the closed-form orthogonal Procrustes U_R inside;
    coarse search over rotations, then geodesic descent on SO(3).

    Returns ``(SB_aligned, stats)``: B's sphere points R̂ s_B, and the stats of ``sphereshape
    align`` (``rotation``, ``orthogonal``, ``h``, ``h_identity``, ``candidates``,
    ``ambiguous``, ``competitors``, ``warnings``, ``time_s``, ...). With ``ground_truth`` (A and
    B share one connectivity), ``stats["ground_truth"]`` has the correspondence errors of the
    identity, R̂ and the oracle rotation.

    Other ``options`` (Rust ``AlignOptions``): ``axes_level`` (2), ``angles`` (12), ``top``
    (12), ``group`` ("o3"), ``normals`` ("vertex"), ``select`` ("balanced"), ``method``
    ("gradient"), ...
    """
    o = dict(options)
    o["level"] = int(level)
    return _pairwise(_rs.align, VA, FA, SA, VB, FB, SB, o, ground_truth)


def register(
    VA: ArrayLike,
    FA: ArrayLike,
    SA: ArrayLike,
    VB: ArrayLike,
    FB: ArrayLike,
    SB: ArrayLike,
    level: int = 5,
    ground_truth: bool = False,
    **options: Any,
) -> Tuple[np.ndarray, Dict[str, Any]]:
    """Registers B's parametrization onto A's (``sphereshape register``): the rigid alignment
    (normal fields on K of level ``level``; every screened candidate rotation rescored by the
    first warp step), then a warp of the sphere, composed of steps normalize(p + Σ c_j e_j(p))
    along gradients of spherical harmonics, fitted by L-BFGS so that B's heat kernel signatures
    (Sun, Ovsjanikov & Guibas 2009, from Laplace–Beltrami eigenpairs) land on A's, and a
    flip-free final step. Vertex indices are never compared across A and B.

    Returns ``(SB_registered, stats)``: B's new sphere points (``#V_B by 3``, unit norm, B's
    faces), a bijective map (no flipped face, cover degree 1), and the stats of ``sphereshape
    register`` (``time_s``, ``iterations``, ``objective_before``/``objective_after``,
    ``flips``, ``log2_before``/``log2_after``, ``rotation``, ``options``, ...), among them
    ``confidence`` (in [0, 1], warned below 0.5), ``distortion`` (the correspondence's
    isometric distortion) and ``basin_margin`` (how far the runner-up basin was), with
    ``warnings`` saying what a low value means. The finalists (``finalist_ratio`` 4,
    ``max_finalists`` 5) are decided by the correspondence's distortion times the final
    mismatch. With
    ``ground_truth`` (A and B share one connectivity), ``stats["ground_truth"]`` has the
    correspondence errors of the identity, the rigid rotation and the registered map.

    Other ``options`` (Rust ``RegisterOptions``): ``eigenpairs`` (100), ``times`` (8),
    ``sample_level`` (4), ``schedule`` (list of ``{"degree", "lambda"}``), ``barrier``,
    ``max_iterations``, ``untangle`` (a dict ``{"weight": 1.0, "rounds": 30, "iterations":
    100}``, missing keys taking these values), ``align`` (options of :func:`align`, with ``top``
    6 instead of 12: missing keys take the registration's defaults), ...
    """
    o = dict(options)
    al = dict(o.get("align", {}))
    al["level"] = int(level)
    o["align"] = al
    return _pairwise(_rs.register, VA, FA, SA, VB, FB, SB, o, ground_truth)


def register_group(
    members: Sequence[Tuple[ArrayLike, ArrayLike, ArrayLike]],
    level: int = 5,
    max_rounds: int = _UNSET,
    tol: float = _UNSET,
    **pairwise: Any,
) -> Dict[str, Any]:
    """Groupwise registration of a family ``members`` of ``(V, F, S)`` (mesh and its sphere
    points; any connectivity, at least two): every member registered to the first, then, for up
    to ``max_rounds`` rounds (default 2), every member registered to the Karcher mean of the
    current remeshes over K of level ``level``, until successive means are closer than ``tol``
    (Kendall ρ, default 1e-3), so the result does not depend on which member comes first.
    ``pairwise``: options of :func:`register` (Rust ``RegisterOptions``).

    Returns a dict: ``spheres`` (per member its registered sphere points, ``#V by 3``, bijective
    on its faces), ``mean`` (the final Karcher mean pre-shape, ``#K by 3``), ``remeshes``
    (``members by #K by 3``, in correspondence through K) and ``stats`` (``rounds``, ``flips``,
    ``time_s``, ``options``, ...).
    """
    o: Dict[str, Any] = {"level": int(level), "max_rounds": max_rounds, "tol": tol}
    if pairwise:
        o["pairwise"] = dict(pairwise)
    ms = [(_points(v, f"member {i} V"), _faces(f, f"member {i} F"), _points(s, f"member {i} S"))
          for i, (v, f, s) in enumerate(members)]
    spheres, mean, remeshes, stats = _rs.register_group(ms, _opts(o))
    st = json.loads(stats)
    rec = st.pop("record")
    rec["options"] = st["options"]
    return {"spheres": spheres, "mean": mean, "remeshes": remeshes, "stats": rec}


def _clouds(clouds: Sequence[ArrayLike]) -> List[np.ndarray]:
    return [_points(c, f"cloud {i}") for i, c in enumerate(clouds)]


def distance(X: ArrayLike, Y: ArrayLike, group: str = "o3", kind: str = "riemannian") -> float:
    """Kendall shape distance between two ``#points by 3`` configurations in correspondence:
    pre-shapes (centred, unit Frobenius norm), optimal alignment in ``group`` (``"o3"``:
    rotations and reflections, as Mio, Bowers et al.; ``"so3"``: rotations only), then the
    Riemannian distance ρ = atan2(‖Q̂ − cP‖, c) (``kind="riemannian"``; ``"full"``: sin ρ;
    ``"partial"``: 2 sin(ρ/2)). Accurate to ~1e-8 relative down to ρ ≈ 1e-9."""
    return _rs.distance(_points(X, "X"), _points(Y, "Y"), group, kind)


def distance_matrix(
    clouds: Sequence[ArrayLike],
    group: str = "o3",
    kind: str = "riemannian",
    metric: str = "kendall",
    faces: Optional[ArrayLike] = None,
    coefficients: Coefficients = _UNSET,
    reparametrize: bool = _UNSET,
    **geodesic: Any,
) -> np.ndarray:
    """The symmetric ``k by k`` matrix of distances over ``clouds`` (in parallel). With
    ``metric="kendall"`` (the default) the :func:`distance` of ``kind``; with ``"srnf"`` the
    :func:`srnf_distance` of every pair (``kind`` must stay ``"riemannian"``); with ``"h2"``
    the H² geodesic distance √E of every pair (one path-straightening solve per pair,
    ``coefficients`` as in :func:`h2_norm2`). ``srnf`` and ``h2`` need ``faces`` (``#F by 3``).
    For shapes over the icosphere K, ``reparametrize`` (default) compares every pair modulo
    reparametrization (:func:`srnf_reparametrize` of the second onto the first). Other
    ``geodesic`` keywords: the H² options of :func:`h2_geodesic` (``tolerance``,
    ``max_iterations``, ``frames``, ...; ``group`` is the matrix's own, for every metric)."""
    if metric == "kendall":
        return _rs.distance_matrix(_clouds(clouds), group, kind)
    if kind != "riemannian":
        raise SphereshapeError(f"kind={kind!r} is a Kendall distance; metric={metric!r} has one distance")
    f = None if faces is None else _faces(faces, "faces")
    o = _geodesic_options(coefficients=coefficients, reparametrize=reparametrize, **geodesic)
    return _rs.metric_distance_matrix(_clouds(clouds), f, metric, group, _opts(o))


def srnf(V: ArrayLike, F: ArrayLike) -> np.ndarray:
    """The square-root normal field (Jermyn, Kurtek, Klassen & Srivastava, ECCV 2012) of the
    surface ``(V, F)``: per face ``q_f = n_f/√|n_f|`` with ``n_f = ½ (v_j − v_i) × (v_k − v_i)``
    (``0`` for a face of zero area), a ``#F by 3`` array; ``Σ|q_f|²`` is the area."""
    return _rs.srnf(_points(V, "V"), _faces(F, "F"))


def srnf_distance(A: ArrayLike, B: ArrayLike, F: ArrayLike, group: str = "so3") -> float:
    """The SRNF distance ``min_R ‖q_A − R q_B‖`` of two shapes on the faces ``F`` (``#V by 3``
    each), both scaled to unit area first, ``R`` in SO(3) (default) or O(3): in ``[0, 2]``
    (docs/elastic.md)."""
    return _rs.srnf_distance(_points(A, "A"), _points(B, "B"), _faces(F, "F"), group)


def srnf_reparametrize(
    A: ArrayLike, B: ArrayLike, F: ArrayLike, group: str = "o3", options: Optional[Dict[str, Any]] = None
) -> Tuple[np.ndarray, Dict[str, Any]]:
    """The SRNF distance of two shapes over the icosphere K (``#K by 3`` each, K's faces ``F``)
    modulo reparametrization: B's remesh composed with the flip-free warp γ of the sphere (and
    the rotation in ``group``) that minimizes ``‖q_A − O q(B ∘ γ)‖`` (Jermyn et al., ECCV
    2012), coarse to fine (docs/elastic.md). Returns ``(B∘γ, stats)``: B resampled at γ(K)
    (``#K by 3``, not rotated) and ``distance_before``, ``distance``, ``rotation``, ``warp``,
    ``targets`` (γ(K)), ``sphere``, ``sphere_flips``, ``distortion``, ``steps``, ``time_s``.
    ``options``: the fields of the library's ``ReparamOptions`` (``schedule`` of
    ``{"level", "degree"}``, ``lambda``, ``max_iterations``, ``tolerance``, ``group``)."""
    o = None if options is None else json.dumps(options)
    res, _targets, st = _rs.srnf_reparametrize(_points(A, "A"), _points(B, "B"), _faces(F, "F"), group, o)
    return res, json.loads(st)


def srnf_step_objective(
    A: ArrayLike,
    F: ArrayLike,
    BV: ArrayLike,
    BF: ArrayLike,
    BS: ArrayLike,
    base: ArrayLike,
    degree: int,
    lam: float,
    c: Sequence[float],
    group: str = "so3",
) -> Tuple[float, np.ndarray]:
    """One warp step's objective of :func:`srnf_reparametrize` and its exact gradient:
    ``E(c) = 2 − 2 tr(Oᵀ M)/(‖q_A‖ ‖q_x‖) + lam Σ_j l_j(l_j+1) c_j²`` with ``x_v = B(p_v)``,
    ``p_v = normalize(u_v + Σ_j c_j e_j(u_v))`` (docs/elastic.md): A ``#N by 3`` on ``F``, B's
    surface ``BV`` on ``BF`` with its sphere map ``BS``, ``base`` the unit points ``u_v``,
    ``2L(L+2)`` coefficients ``c`` of the degree-L fields. Returns ``(E, dE/dc)``."""
    e, g = _rs.srnf_step_objective(
        _points(A, "A"), _faces(F, "F"), _points(BV, "BV"), _faces(BF, "BF"), _points(BS, "BS"),
        _points(base, "base"), int(degree), float(lam), [float(x) for x in c], group,
    )
    return e, np.asarray(g)


def h2_norm2(q: ArrayLike, h: ArrayLike, F: ArrayLike, coefficients: Coefficients = "stretch") -> float:
    """``G_q(h, h)``, the squared H² norm of the vertex velocities ``h`` (``#V by 3``) at the
    shape ``q`` (``#V by 3``) on the faces ``F``: ``a0 Σ m_v|h_v|² + Σ_f a_f (a1|A_m|² +
    b1|A_+|² + c1|A_⊥|² + d1|A_0|²) + a2 Σ_v |(Lh)_v|²/m_v`` (Su, Bauer, Preston, Laga &
    Klassen, JMIV 2020; Hartman et al., IJCV 2023; docs/elastic.md). ``coefficients``: a
    preset (``stretch``, ``second-order``, ``bend``, ``first-order``, ``h1``) or six numbers
    ``(a0, a1, b1, c1, d1, a2)``."""
    return _rs.h2_norm2(_points(q, "q"), _points(h, "h"), _faces(F, "F"), _coefficients(coefficients))


def path_energy(path: ArrayLike, F: ArrayLike, coefficients: Coefficients = "stretch") -> float:
    """The discrete path energy ``(T − 1) Σ_i G_{(q_i+q_{i+1})/2}(q_{i+1} − q_i)`` of a
    ``T by #V by 3`` path of shapes on the faces ``F`` (``+inf`` when a face collapses)."""
    return _rs.path_energy(_path(path), _faces(F, "F"), _coefficients(coefficients))


def path_energy_gradient(
    path: ArrayLike, F: ArrayLike, coefficients: Coefficients = "stretch"
) -> Tuple[float, np.ndarray]:
    """``(E, ∇E)``: :func:`path_energy` and its exact gradient with respect to every shape of
    the path (``T by #V by 3``, endpoints included)."""
    return _rs.path_energy_gradient(_path(path), _faces(F, "F"), _coefficients(coefficients))


def h2_geodesic(
    X: ArrayLike,
    Y: ArrayLike,
    F: ArrayLike,
    frames: int = _UNSET,
    group: str = _UNSET,
    coefficients: Coefficients = _UNSET,
    tolerance: float = _UNSET,
    max_iterations: int = _UNSET,
    reparametrize: bool = _UNSET,
    window: int = _UNSET,
) -> Tuple[np.ndarray, Dict[str, Any]]:
    """The H² geodesic between two shapes on the faces ``F`` by path straightening: both
    centred at unit area, Y turned onto X (``group``), the straight line refined coarse to fine
    in time (3, 5, 9, ... shapes) by preconditioned L-BFGS until the energy falls by less than
    ``tolerance`` relative over ``window`` iterations. The keywords are the library's
    ``GeodesicOptions`` (``sphereshape.defaults()["h2_geodesic"]``: ``frames`` 9, ``group``
    ``"o3"``, ``coefficients`` the ``stretch`` preset, ``tolerance`` 1e-7, ``window`` 10,
    ``max_iterations`` 5000, ``reparametrize`` true), the same keys as ``sphereshape geodesic
    --options``. Returns ``(path, stats)``: the ``frames by #V by 3`` path and the stats of
    ``sphereshape geodesic --metric h2`` (``a``, ``b``, ``frames`` and ``strip``, the files,
    ``None``; ``metric``, ``energy``, ``distance`` = √E, ``linear_energy``, ``step_energies``,
    ``stages``, ``history``, ``converged``, ``rotation``, ``group``, ``coefficients``,
    ``min_face_area``, ``reparametrization``, ``time_s``, ``peak_memory_bytes``). For shapes over
    the icosphere K, ``reparametrize`` (default) first reparametrizes Y onto X
    (:func:`srnf_reparametrize`): the path ends at Y ∘ γ."""
    o = _geodesic_options(
        frames=frames, group=group, coefficients=coefficients, tolerance=tolerance,
        max_iterations=max_iterations, reparametrize=reparametrize, window=window,
    )
    p, st = _rs.h2_geodesic(_points(X, "X"), _points(Y, "Y"), _faces(F, "F"), _opts(o))
    return p, json.loads(st)


def permanova(
    distances: ArrayLike, groups: Sequence[str], permutations: int = _UNSET, seed: int = _UNSET
) -> Dict[str, Any]:
    """PERMANOVA of a grouping on a distance matrix (Anderson, "A new method for
    non-parametric multivariate analysis of variance", Austral Ecology 2001), as the study
    computes it: ``distances`` is ``N by N`` (symmetric, zero diagonal, any metric), ``groups``
    one group name per member. Returns a dict: ``pseudo_f`` = (SS_A/(a−1)) / (SS_W/(N−a)),
    ``p_value`` = (1 + #{F_π ≥ F}) / (1 + P) over ``permutations`` seeded label permutations
    (default 9,999, seed 0; the same on any number of threads), ``p_standard_error``,
    ``ss_total``, ``ss_within``, ``ss_between``, ``r_squared``, ``members``, ``groups``,
    ``group_names`` (in order of first appearance)."""
    o = _opts({"permutations": permutations, "seed": seed})
    return json.loads(_rs.permanova(np.ascontiguousarray(distances, dtype=np.float64), [str(g) for g in groups], o))


def nearest_neighbour(distances: ArrayLike, groups: Sequence[str]) -> Dict[str, Any]:
    """Leave-one-out 1-nearest-neighbour classification by a distance matrix (``N by N``): each
    member gets the group of its nearest other member (ties to the lower index). Returns a dict:
    ``accuracy`` (0 to 1), ``per_group`` (in the order of ``group_names``), ``nearest`` (each
    member's nearest other member, an index), ``misclassified`` (indices), ``ties`` (members
    whose nearest distance ties with a member of another group), ``group_names``."""
    return json.loads(_rs.nearest_neighbour(np.ascontiguousarray(distances, dtype=np.float64), [str(g) for g in groups]))


def distance_block(
    rows: Sequence[ArrayLike],
    first_row: int,
    cols: Sequence[ArrayLike],
    first_col: int,
    group: str = "o3",
    kind: str = "riemannian",
) -> np.ndarray:
    """The ``len(rows) by len(cols)`` block of :func:`distance` between the clouds ``rows`` and
    ``cols`` (all ``#points by 3`` and in correspondence): entry ``[i, j]`` is the distance of
    ``rows[i]`` and ``cols[j]``. ``first_row`` and ``first_col`` are the global indices of
    ``rows[0]`` and ``cols[0]`` in the whole collection; they number the clouds in errors. The
    entries are bitwise equal to the same entries of :func:`distance_matrix` over any collection
    holding these clouds, so a matrix computed block by block elsewhere (array jobs, a cluster)
    is the in-process one (docs/distributed.md); :mod:`sphereshape.distributed` does this on
    Dask."""
    first_row, first_col = int(first_row), int(first_col)
    if first_row < 0 or first_col < 0:
        raise SphereshapeError(f"first_row and first_col must be at least 0, got {first_row}, {first_col}")
    return _rs.distance_block(
        [_points(c, f"cloud {first_row + i}") for i, c in enumerate(rows)], first_row,
        [_points(c, f"cloud {first_col + j}") for j, c in enumerate(cols)], first_col,
        group, kind,
    )


def mean(
    clouds: Sequence[ArrayLike],
    group: str = "o3",
    method: str = "karcher",
    tol: float = _UNSET,
    max_iter: int = _UNSET,
    metric: str = "kendall",
    faces: Optional[ArrayLike] = None,
    coefficients: Coefficients = _UNSET,
    frames: int = _UNSET,
    reparametrize: bool = _UNSET,
    frechet: bool = _UNSET,
) -> Tuple[np.ndarray, Dict[str, Any]]:
    """The Fréchet (Karcher) mean shape (``method="karcher"``: minimizes Σρᵢ², Mio, Bowers et
    al., eq. 21) or the full Procrustes mean (``"procrustes"``: minimizes Σ sin²ρᵢ).

    Returns ``(M, stats)``: the mean pre-shape ``#points by 3`` (centred, unit Frobenius norm,
    in the frame of ``clouds[0]``) and the stats of ``sphereshape mean``: ``mean`` (``M``
    again), ``iterations``, ``gradient_norm`` (the tangent-mean norm at the end, ≤ ``tol``,
    default 1e-12), ``distances`` (each shape's ρ to the mean), ``max_distance``, ``status``,
    ``time_s``, ...

    With ``metric="h2"`` (``faces`` needed): the inductive H² mean along geodesics of
    ``frames`` shapes (docs/elastic.md), near unit area in the first member's frame, with the
    stats of ``sphereshape mean --metric h2`` (``inputs``, ``None``; ``metric``,
    ``coefficients``, ``step_energies``, ``distances`` (each member's H² distance to the mean),
    ``frechet`` (their sum of squares), ``converged``, ``iterations``, ``time_s``,
    ``peak_memory_bytes``) and ``mean``; for shapes over K, ``reparametrize`` (default)
    reparametrizes each member onto the running mean first. ``coefficients``, ``frames``,
    ``reparametrize`` and ``group`` set the geodesics' options and ``frechet`` (default true)
    whether the distances are computed: the library's ``MeanOptions``
    (``sphereshape.defaults()["h2_mean"]``), the keys of ``sphereshape mean --metric h2
    --options``.
    """
    if metric == "h2":
        if faces is None:
            raise SphereshapeError("metric='h2' needs faces (#F by 3)")
        geo = _geodesic_options(coefficients=coefficients, frames=frames, reparametrize=reparametrize, group=group)
        m, stats = _rs.h2_mean(
            _clouds(clouds), _faces(faces, "faces"), _opts({"geodesic": geo, "frechet": frechet})
        )
        st = json.loads(stats)
        st["mean"] = m
        return m, st
    if metric != "kendall":
        raise SphereshapeError(f"metric={metric!r}: the mean is computed under 'kendall' or 'h2'")
    o = _opts({"tol": tol, "max_iter": max_iter})
    m, stats = _rs.mean(_clouds(clouds), group, method, o)
    st = json.loads(stats)
    st["mean"] = m
    return m, st


def geodesic(
    X: ArrayLike,
    Y: ArrayLike,
    t: Union[float, Sequence[float], None] = None,
    group: str = "o3",
    metric: str = "kendall",
    faces: Optional[ArrayLike] = None,
    coefficients: Coefficients = _UNSET,
    frames: int = _UNSET,
    reparametrize: bool = _UNSET,
) -> np.ndarray:
    """Points of the shape-space geodesic Λ(t) = cos(ρt) P + sin(ρt) (Q̂ − cP)/‖Q̂ − cP‖ from
    X's pre-shape P (t = 0) to Y's optimally aligned pre-shape Q̂ (t = 1) (Mio, Bowers et al.,
    eq. 20). A scalar ``t`` gives one ``#points by 3`` pre-shape, a sequence a
    ``len(t) by #points by 3`` array.

    With ``metric="h2"`` (``faces`` needed, ``t`` left out): the ``frames by #V by 3`` H² path
    of :func:`h2_geodesic` (its stats come from :func:`h2_geodesic` itself)."""
    if metric == "h2":
        if faces is None or t is not None:
            raise SphereshapeError("metric='h2' needs faces and takes frames=T, not t")
        return h2_geodesic(
            X, Y, faces, frames=frames, group=group, coefficients=coefficients, reparametrize=reparametrize
        )[0]
    if metric != "kendall":
        raise SphereshapeError(f"metric={metric!r}: geodesics are computed under 'kendall' or 'h2'")
    if t is None:
        raise SphereshapeError("metric='kendall' needs t (a time or a sequence of times)")
    scalar = np.ndim(t) == 0
    ts = [float(x) for x in np.atleast_1d(np.asarray(t, dtype=np.float64))]
    path, _rho = _rs.geodesic(_points(X, "X"), _points(Y, "Y"), ts, group)
    return path[0] if scalar else path


def pca(clouds: Sequence[ArrayLike], group: str = "o3") -> Dict[str, Any]:
    """Tangent PCA at the Karcher mean (Dryden & Mardia 1998): every shape aligned to the mean
    and log-mapped to its tangent space, PCA by the ``k by k`` Gram matrix.

    Returns a dict: ``mean`` (``#points by 3``), ``modes`` (``m by #points by 3`` unit tangent
    vectors), ``eigenvalues``, ``std_devs``, ``explained`` (fractions), ``total_variance``,
    ``scores`` (per shape), ``tangent_mean_norm``, ``mean_iterations``, ``time_s``: the stats
    of ``sphereshape pca`` (its ``mode_meshes`` and ``picture_steps`` empty, ``picture_size``
    ``None``) plus ``mean`` and ``modes``."""
    mu, modes, stats = _rs.pca(_clouds(clouds), group)
    d = json.loads(stats)
    d["mean"] = mu
    d["modes"] = modes
    return d


def chain(
    meshes: Sequence[Mesh],
    level: int = 5,
    param: Optional[Dict[str, Any]] = None,
    align: Optional[Dict[str, Any]] = None,
    normals: str = "vertex",
    register: Optional[Dict[str, Any]] = None,
) -> Tuple[List[Dict[str, Any]], Mesh, Dict[str, Any]]:
    """Raw meshes of any connectivity through the pipeline: each is parametrized (``param``:
    options of :func:`parametrize`; by default the pure log² energy, whose maps of different
    poses correspond), its parametrization aligned to the first mesh's (``align``:
    options of :func:`align`, on K of level min(level, 5)) and remeshed over the icosphere K of
    ``level``. With ``register`` (options of :func:`register_group`, ``{}`` for its defaults;
    at least two meshes), the family is registered groupwise after the alignment and every
    member is remeshed through its registered map. Vertex indices are never compared across
    meshes.

    Returns ``(members, K, stats)``: per mesh a dict with ``sphere``, ``aligned_sphere``
    (``#V by 3``), ``points`` and ``normals`` (``#K by 3``, in correspondence across members),
    and with ``register`` its ``registered_sphere`` (``#V by 3``); ``K = (V_K, F_K)``;
    ``stats["members"]`` per mesh (``param``, ``align``, ``warnings``, ``rotation``,
    ``time_s``), ``stats["registration"]`` the groupwise record (or ``None``).
    """
    o = {"level": int(level), "normals": normals}
    if param:
        o["param"] = dict(param)
    if align:
        o["align"] = dict(align)
    if register is not None:
        o["register"] = dict(register)
    ms = [(_points(v, f"mesh {i} V"), _faces(f, f"mesh {i} F")) for i, (v, f) in enumerate(meshes)]
    members, k, stats = _rs.chain(ms, _opts(o))
    keys = ("sphere", "aligned_sphere", "points", "normals", "registered_sphere")
    out = [{key: a for key, a in zip(keys, m) if a is not None} for m in members]
    return out, k, json.loads(stats)


def ablate(
    meshes: Sequence[Mesh],
    names: Optional[Sequence[str]] = None,
    energies: Sequence[str] = _UNSET,
    flattens: Sequence[str] = _UNSET,
    guards: Sequence[Optional[float]] = _UNSET,
    remesh_level: Optional[int] = None,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    remesh_terms: Sequence[Optional[Dict[str, float]]] = _UNSET,
) -> Dict[str, Any]:
    """The ablation grid of ``sphereshape ablate``: every energy × flattening × sliver guard
    (threshold on Γ/γ, ``None`` for the pure energy) × remesh terms (dicts as the ``remesh``
    option of :func:`parametrize`, ``None`` for none; default: ``[None]``, the pure energy) on every
    mesh, each map scored under every energy and, with ``remesh_level``, by its remesh over K
    (Hausdorff distance, min-angle shares, aspect ratios). A combination that fails becomes a row with ``status`` ``"failed"``
    and its ``error``.

    Returns ``{"rows": [...], "options": ..., "pictures": [...]}``; with ``out`` the report
    (results.csv/json/md, convergence.csv, convergence and summary PNGs and, with
    ``remesh_level``, the Pareto fronts) is written there too.
    """
    names = [f"mesh {i}" for i in range(len(meshes))] if names is None else [str(n) for n in names]
    o = _opts({
        "energies": energies if energies is _UNSET else list(energies),
        "flattens": flattens if flattens is _UNSET else list(flattens),
        "guards": guards if guards is _UNSET else list(guards),
        "remesh_terms": remesh_terms if remesh_terms is _UNSET else list(remesh_terms),
        "remesh_level": remesh_level,
    })
    ms = [(_points(v, f"mesh {i} V"), _faces(f, f"mesh {i} F")) for i, (v, f) in enumerate(meshes)]
    return json.loads(_rs.ablate(ms, names, o, None if out is None else str(out)))


def load_shapes(
    paths: Sequence[Union[str, "os.PathLike[str]"]],
    template: Optional[Union[str, "os.PathLike[str]"]] = None,
) -> Dict[str, Any]:
    """Shapes in correspondence from files: meshes sharing one connectivity or ``.npy`` clouds
    (``#points by 3``), as the shape commands of the command line load them (with the
    correspondence check; the error names the remedy, :func:`chain`, for meshes of different
    connectivity).

    Returns ``names``, ``clouds`` (``k by #points by 3``), ``faces`` (or ``None``),
    ``mean_size`` (mean centroid size) and ``k_level`` (the icosphere K they live over, or
    ``None``)."""
    names, clouds, faces, size, level = _rs.load_shapes(
        [str(p) for p in paths], None if template is None else str(template)
    )
    return {"names": names, "clouds": clouds, "faces": faces, "mean_size": size, "k_level": level}


def k_level(points: int, faces: Optional[ArrayLike] = None) -> Optional[int]:
    """The level L of the icosphere K when ``points`` = 10·4^L + 2 and ``faces`` are exactly K's
    faces, else ``None``."""
    return _rs.k_level(int(points), None if faces is None else _faces(faces, "faces"))


def rotation_recovery(
    V: ArrayLike, F: ArrayLike, S: ArrayLike, rotation: ArrayLike, level: int = 5, **options: Any
) -> Dict[str, Any]:
    """The rotation-recovery check: ``(V, F)`` with its parametrization ``S`` aligned to itself
    with its sphere turned by ``rotationᵀ``; returns ``error_deg`` (angle between the recovered
    and the true rotation), ``truth`` and the ``alignment`` stats."""
    r = np.asarray(rotation, dtype=np.float64)
    if r.shape != (3, 3):
        raise SphereshapeError(f"rotation must be 3 by 3, got shape {r.shape}")
    o = dict(options)
    o["level"] = int(level)
    return json.loads(
        _rs.rotation_recovery(_points(V, "V"), _faces(F, "F"), _points(S, "S"), r.tolist(), _opts(o))
    )


def render(
    meshes: Sequence[Union[Mesh, Tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]]],
    size: Optional[Tuple[int, int]] = None,
    columns: Optional[int] = None,
    view: Tuple[float, float] = (30.0, 20.0),
    up: str = "auto",
    wireframe: bool = False,
    labels: Optional[Sequence[Optional[str]]] = None,
    texture: Optional[str] = None,
    same_scale: bool = False,
    supersample: int = 2,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
) -> np.ndarray:
    """Renders meshes side by side into one RGB image (the renderer of ``sphereshape render``):
    orthographic camera from azimuth, elevation ``view`` in degrees, measured in the meshes' own
    upright frame (``up="auto"``: their pooled principal axes, docs/cli.md "the upright view")
    or a world axis's (``"x"``, ``"y"``, ``"z"``, ``"-x"``, ``"-y"``, ``"-z"``), z-buffer, Lambert shading, optional wireframe (left out on a panel whose edges are
    shorter than 3 pixels), ``labels`` above the panels, ``supersample²`` samples per pixel.

    ``meshes``: ``(V, F)`` pairs, or ``(V, F, S)`` with per-vertex sphere points ``S`` to texture
    the mesh through its parametrization with ``texture`` (``"checkerboard"``, ``"latlong"``,
    ``"octants"`` or a PNG path). ``size`` is ``(width, height)`` in pixels, default 600 × 600
    per panel in one row (``columns`` per row otherwise). Returns a ``height by width by 3`` uint8 array; with ``out`` also writes a
    PNG."""
    n = len(meshes)
    cols = n if columns is None else max(1, min(int(columns), n))
    rows = -(-n // cols)
    w, h = (600 * cols, 600 * rows) if size is None else (int(size[0]), int(size[1]))
    opts = {
        "width": w,
        "height": h,
        "columns": None if columns is None else int(columns),
        "view": {"azimuth_deg": float(view[0]), "elevation_deg": float(view[1]), "up": up},
        "wireframe": bool(wireframe),
        "same_scale": bool(same_scale),
        "supersample": int(supersample),
    }
    panels = []
    for i, m in enumerate(meshes):
        v, f = _points(m[0], f"mesh {i} V"), _faces(m[1], f"mesh {i} F")
        s = _points(m[2], f"mesh {i} S") if len(m) > 2 and m[2] is not None else None
        label = None if labels is None or i >= len(labels) else labels[i]
        panels.append((v, f, s, label, None))
    img = _rs.render(panels, _opts(opts), texture)
    if out is not None:
        _rs.write_png(str(out), img)
    return img


def write_png(path: Union[str, "os.PathLike[str]"], image: ArrayLike) -> None:
    """Writes a ``height by width by 3`` uint8 RGB image as PNG, atomically."""
    a = np.ascontiguousarray(image, dtype=np.uint8)
    _rs.write_png(str(path), a)


def bar_chart(
    path: Union[str, "os.PathLike[str]"],
    title: str,
    categories: Sequence[str],
    series: Dict[str, Sequence[float]],
    y_label: str = "",
) -> None:
    """Writes a grouped bar chart PNG (one group per category, one bar per series) with the
    charts of the library (plotters' bitmap backend, embedded DejaVu font; no matplotlib)."""
    _rs.bar_chart(
        str(path), title, [str(c) for c in categories],
        [(str(k), [float(x) for x in v]) for k, v in series.items()], y_label,
    )


def scatter_chart(
    path: Union[str, "os.PathLike[str]"],
    title: str,
    series: Dict[str, Tuple[Sequence[float], Sequence[float]]],
    x_label: str = "",
    y_label: str = "",
    log_x: bool = False,
    log_y: bool = False,
    legend: str = "upper-right",
) -> None:
    """Writes a scatter chart PNG (900 × 600): one marker series per entry of ``series``
    (``name: (xs, ys)``), optional log axes (values must then be positive; labels at 1, 2 and 5
    times the powers of ten), the legend in a corner (``upper-right``, ``upper-left``,
    ``lower-right``, ``lower-left``) or ``hidden``, with the charts of the library (no
    matplotlib)."""
    _rs.scatter_chart(
        str(path), title,
        [(str(k), [float(x) for x in xs], [float(y) for y in ys]) for k, (xs, ys) in series.items()],
        x_label, y_label, bool(log_x), bool(log_y), str(legend),
    )


def _register_option(register: Any) -> Optional[Dict[str, Any]]:
    """The study's ``register`` option as the library takes it: ``True`` → ``{}`` (the groupwise
    registration with its defaults), ``False``/``None`` → ``None`` (off), a dict as it is."""
    if register is True:
        return {}
    if register is False or register is None:
        return None
    if isinstance(register, dict):
        return dict(register)
    raise SphereshapeError(
        f"register must be True, False, None or a dict of register_group options, got {type(register).__name__}"
    )


def study(
    inputs: Sequence[Union[str, "os.PathLike[str]"]],
    out: Union[str, "os.PathLike[str]"],
    client: Any = None,
    **options: Any,
) -> Dict[str, Any]:
    """A study of a collection of surfaces (``sphereshape study``): every input (mesh files or
    folders of them) checked, parametrized, aligned to a reference and remeshed over K (cached
    in ``out/cache``; a member that fails is listed with its reason and the study goes on), then
    the Kendall distance matrix, Karcher mean, tangent PCA, classical MDS, the geodesic between
    the two farthest members, the groups (their means, dispersion, outliers, PERMANOVA and
    leave-one-out nearest-neighbour classification: docs/study.md), pictures and the
    self-contained ``report.html`` in ``out``.

    ``options``: ``level`` (5), ``reference`` (a member's name or path; default the medoid of a
    first rigid pass), ``groups`` (default: each input folder is a group; a dict
    ``{name: group}`` or the path of a ``name,group`` CSV file), ``permanova`` (a dict:
    ``permutations`` 9999, ``seed`` 0), ``group`` ("o3"), ``jobs`` (0), ``pca_modes`` (3),
    ``geodesic_frames`` (5), ``metric`` ("kendall"; "srnf" or "h2" for the distance matrix,
    in-process only),
    ``quality`` (True), ``param`` and ``align`` (dicts of those stages' options), ``register``
    (the aligned members registered groupwise before they are remeshed: ``True``, the default,
    with :func:`register_group`'s default options; a dict of its options, ``{}`` the same as
    ``True``, missing keys taking their defaults; ``False`` or ``None`` compares the rigidly
    aligned members, as ``sphereshape study --no-register``), ``surface`` (how a label-map
    member, ``.nii``, ``.nii.gz``, ``.nrrd``, ``.nhdr``, ``.mha``, ``.mhd``, becomes its surface:
    a dict with ``label``, default every non-zero voxel, ``threshold``, ``closing``, ...). With a
    ``dask.distributed.Client``, the parametrizations run one task per mesh and the distance
    matrix tile by tile on the cluster (:mod:`sphereshape.distributed`); the results are bitwise
    identical to the in-process study. Returns ``summary.json`` as a dict.
    """
    options = dict(options)
    if "register" in options:
        options["register"] = _register_option(options["register"])
    if isinstance(options.get("groups"), (str, os.PathLike)):
        options["groups"] = _rs.read_groups_csv(str(options["groups"]))
    o = _opts(options)
    ins = [str(p) for p in inputs]
    outs = str(out)
    if client is None:
        return json.loads(_rs.study(ins, outs, o))
    if options.get("metric", "kendall") != "kendall":
        raise SphereshapeError("a study on a Dask client computes Kendall distances only; leave out client for metric='srnf' or 'h2'")
    from . import distributed

    paths = _rs.expand_inputs(ins)
    param_opts = dict(options.get("param") or {})
    distributed.param_many(paths, outs, client=client, **param_opts)
    members, clouds = _rs.study_members(ins, outs, o)
    d = distributed.distance_matrix(clouds, client=client, group=options.get("group", "o3"))
    return json.loads(_rs.study_finish(outs, o, members, np.ascontiguousarray(d)))



def _vertex_options(permutations: Any, seed: Any, alpha: Any, tfce: Any, scale: Any, local_radius: Any) -> str:
    t: Any = _UNSET
    if tfce is False or tfce is None:
        t = None
    elif isinstance(tfce, dict):
        t = tfce
    return _opts(
        {"permutations": permutations, "seed": seed, "alpha": alpha, "tfce": t, "scale": scale, "local_radius": local_radius}
    )


def _vertex_arrays(d: Dict[str, Any]) -> Dict[str, Any]:
    """The per-vertex lists of a result as numpy arrays."""
    for k in ("difference", "effect", "mean", "normals", "points", "areas"):
        if k in d:
            d[k] = np.asarray(d[k], dtype=np.float64)
    d["degenerate"] = np.asarray(d["degenerate"], dtype=np.int64)
    for m in ("hotelling", "normal"):
        for k in ("statistic", "p", "p_fwe", "q", "tfce", "p_tfce", "null_max", "null_max_tfce"):
            d[m][k] = np.asarray(d[m][k], dtype=np.float64)
    return d


def two_sample_tests(
    points: Sequence[ArrayLike],
    mean: ArrayLike,
    faces: ArrayLike,
    groups: Sequence[str],
    permutations: int = _UNSET,
    seed: int = _UNSET,
    alpha: float = _UNSET,
    tfce: Any = _UNSET,
    scale: bool = _UNSET,
    local_radius: Optional[float] = _UNSET,
) -> Dict[str, Any]:
    """Per-vertex two-sample tests (docs/study.md, "Where do the groups differ") on members
    already in correspondence and aligned (``points``: ``N`` arrays ``#V by 3``, e.g. from
    :func:`procrustes_coordinates`) around ``mean`` (``#V by 3``) over ``faces``, ``groups``
    one of exactly two group names per member (the first to appear is group a; effects are
    b − a). Hotelling's T² of the 3-D displacement and Student's t of the displacement along
    the mean's vertex normal, with ``permutations`` seeded label permutations (default 9,999,
    seed 0; bitwise the same on any number of threads): uncorrected ``p``, max-statistic
    family-wise ``p_fwe``, Benjamini–Hochberg ``q`` and threshold-free cluster enhancement
    ``tfce`` with its family-wise ``p_tfce`` (``tfce=False`` skips it; a dict ``{"h": 2, "e": 1}``
    sets its exponents). ``local_radius=r`` (in ``(0, 1]``, e.g. 0.16) tests every vertex in its
    local frame: each member's point after the rigid fit of its geodesic neighbourhood of radius
    ``r √area`` onto the mean's (what moves a region rigidly is no difference); default
    ``None``, the given positions. Returns a dict: ``hotelling`` and ``normal`` (each with those numpy
    arrays, ``null_max``, ``flagged_fwe``, ``flagged_q``, ``flagged_tfce`` at ``alpha``, default
    0.05), ``difference`` (``#V by 3``, b − a), ``effect`` (its normal component), ``normals``,
    ``areas``, ``sizes``, ``degenerate``, ``group_names``, ``permutations``, ``seed``."""
    o = _vertex_options(permutations, seed, alpha, tfce, scale, local_radius)
    d = json.loads(
        _rs.two_sample_tests(_clouds(points), _points(mean, "mean"), _faces(faces, "faces"), [str(g) for g in groups], o)
    )
    return _vertex_arrays(d)


def vertex_tests(
    clouds: Sequence[ArrayLike],
    faces: ArrayLike,
    groups: Sequence[str],
    group: str = "o3",
    permutations: int = _UNSET,
    seed: int = _UNSET,
    alpha: float = _UNSET,
    tfce: Any = _UNSET,
    scale: bool = _UNSET,
    local_radius: Optional[float] = _UNSET,
) -> Dict[str, Any]:
    """:func:`two_sample_tests` on raw clouds in correspondence (``N`` arrays ``#V by 3``, e.g.
    a study's ``members/*.npy``, any pose): they are put in Procrustes coordinates around their
    Karcher mean in ``group`` first (scaled to the mean centroid size; ``scale=False`` keeps
    each member's size), as the study does. Returns the same dict plus ``mean`` and ``points``
    (the aligned members, ``N by #V by 3``; in their local frames with ``local_radius``)."""
    o = _vertex_options(permutations, seed, alpha, tfce, scale, local_radius)
    d = json.loads(_rs.vertex_tests(_clouds(clouds), _faces(faces, "faces"), [str(g) for g in groups], group, o))
    return _vertex_arrays(d)


def procrustes_coordinates(
    clouds: Sequence[ArrayLike], mean: ArrayLike, group: str = "o3", scale: bool = True
) -> Tuple[np.ndarray, np.ndarray]:
    """Every cloud (``#V by 3``) aligned onto ``mean`` by orthogonal Procrustes in ``group`` and
    scaled to the clouds' mean centroid size (``scale=False``: each keeps its own). Returns
    ``(points, mean)``: ``N by #V by 3`` and the mean pre-shape at the mean size."""
    return _rs.procrustes_coordinates(_clouds(clouds), _points(mean, "mean"), group, scale)


def tfce(values: ArrayLike, vertices: ArrayLike, faces: ArrayLike, h: float = 2.0, e: float = 1.0) -> np.ndarray:
    """Threshold-free cluster enhancement (Smith & Nichols 2009) of a per-vertex map over a
    mesh: ``∫₀^{f_v} e(h)^E h^H dh`` exactly, clusters over the mesh's edges by sign, extents
    the vertex areas (a third of each incident face's area). Returns a float64 array."""
    v = np.asarray(values, dtype=np.float64).ravel().tolist()
    return np.asarray(_rs.tfce(v, _points(vertices, "vertices"), _faces(faces, "faces"), float(h), float(e)))


def bh_qvalues(p: ArrayLike) -> np.ndarray:
    """Benjamini–Hochberg q-values of p-values (statsmodels' ``multipletests(method="fdr_bh")``)."""
    return np.asarray(_rs.bh_qvalues(np.asarray(p, dtype=np.float64).ravel().tolist()))


def _design(design: Dict[str, Sequence[Any]]) -> str:
    cols = []
    for name, values in design.items():
        arr = np.asarray(values)
        if arr.dtype.kind in "biuf":
            cols.append([str(name), [float(x) for x in arr.ravel()]])
        else:
            cols.append([str(name), [str(x) for x in arr.ravel()]])
    return json.dumps(cols, allow_nan=True)


def linear_model(
    responses: ArrayLike,
    design: Dict[str, Sequence[Any]],
    term: str,
    permutations: int = _UNSET,
    seed: int = _UNSET,
    alpha: float = _UNSET,
) -> Dict[str, Any]:
    """The linear model of every column of ``responses`` (``N by m``: one row per member) on an
    intercept and the terms of ``design`` (``{name: N values}``; numbers make a numeric term,
    strings a categorical one in treatment coding), testing ``term`` with the others as
    nuisance, Freedman–Lane permutations (Winkler et al., NeuroImage 2014; default 9,999, seed
    0). Returns a dict: ``coefficients`` (``m by r``), ``statistic`` (t for one column, else F),
    ``is_t``, ``p``, ``p_fwe`` (max over the responses), ``q`` (Benjamini–Hochberg),
    ``df_term``, ``df_residual``, ``null_max``, ``flagged_fwe``, ``flagged_q``."""
    y = np.ascontiguousarray(np.atleast_2d(np.asarray(responses, dtype=np.float64)))
    o = _opts({"permutations": permutations, "seed": seed, "alpha": alpha})
    d = json.loads(_rs.linear_model(y, _design(design), str(term), o))
    for k in ("coefficients", "statistic", "p", "p_fwe", "q", "null_max"):
        d[k] = np.asarray(d[k], dtype=np.float64)
    return d


def adonis(
    distances: ArrayLike,
    design: Dict[str, Sequence[Any]],
    by: str = "sequential",
    permutations: int = _UNSET,
    seed: int = _UNSET,
) -> Dict[str, Any]:
    """PERMANOVA of every term of ``design`` (as :func:`linear_model`'s) on a distance matrix
    (``N by N``), sequential (``by="sequential"``, R vegan's ``adonis2(by="terms")``) or marginal
    (``by="marginal"``, ``by="margin"``) sums of squares, p-values by permutations of the reduced
    model's residual matrix (default 9,999, seed 0). Returns a dict: ``terms`` (each ``name``,
    ``df``, ``ss``, ``r_squared``, ``f``, ``p_value``), ``df_residual``, ``ss_residual``,
    ``ss_total``."""
    o = _opts({"permutations": permutations, "seed": seed})
    return json.loads(_rs.adonis(np.ascontiguousarray(distances, dtype=np.float64), _design(design), by, o))


def model_quality(points: Sequence[ArrayLike], samples: int = _UNSET, seed: int = _UNSET) -> Dict[str, Any]:
    """Compactness, generalization and specificity (Davies et al. 2002) of the linear shape
    model of members in Procrustes coordinates (``N`` arrays ``#V by 3``, input units), by
    number of modes: ``compactness`` (cumulated variance share), ``generalization`` (leave-one-out
    RMS per-vertex reconstruction error) and ``specificity`` (RMS per-vertex distance of
    ``samples`` random model shapes, default 1,000, to their nearest member), with standard
    errors and the ``eigenvalues``."""
    o = _opts({"samples": samples, "seed": seed})
    return json.loads(_rs.model_quality(_clouds(points), o))


def defaults() -> Dict[str, Any]:
    """The default options of every stage (``parametrize``, ``align``, ``register``,
    ``register_group``, ``chain``, ``ablate``, ``mean``, ``render``, ``study``), as the Rust
    library defines them."""
    return json.loads(_rs.default_options())


def __getattr__(name: str) -> Any:
    """``sphereshape.distributed`` on first use: the submodule is imported when asked for, so
    ``import sphereshape`` does not import Dask's modules."""
    if name == "distributed":
        import importlib

        return importlib.import_module(".distributed", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
