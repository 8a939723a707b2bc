"""Type stubs of the public module `sphereshape` (checked against the installed module by
`python -m mypy.stubtest sphereshape`, see validation/test_all.sh). Arrays come back as numpy
arrays: positions and sphere points float64 `#points by 3`, faces int64 `#faces by 3`;
statistics are dicts with the command line's JSON keys. Inputs (`ArrayLike`) may be any array
or nested sequence numpy converts. Options documented as "the library default" are `...` here."""

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import distributed as distributed
from ._sphereshape import MeshFileError as MeshFileError
from ._sphereshape import SphereshapeError as SphereshapeError
from ._sphereshape import __version__ as __version__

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

_F64 = npt.NDArray[np.float64]
_I64 = npt.NDArray[np.int64]
_U8 = npt.NDArray[np.uint8]
ArrayLike = npt.ArrayLike
Mesh = Tuple[_F64, _I64]
Coefficients = Union[str, Sequence[float], Dict[str, float]]
_PathLike = Union[str, os.PathLike[str]]
_Stats = Dict[str, Any]

def read_mesh(path: _PathLike) -> Mesh: ...
def write_mesh(path: _PathLike, V: ArrayLike, F: ArrayLike) -> None: ...
def check(V: ArrayLike, F: ArrayLike) -> _Stats: ...
def decimate(V: ArrayLike, F: ArrayLike, vertices: int = 4) -> Tuple[_F64, _I64, _Stats]: ...
def icosphere(level: int) -> Mesh: ...
def vertex_distortion(V: ArrayLike, F: ArrayLike, S: ArrayLike) -> Dict[str, _F64]: ...
def parametrize(
    V: ArrayLike,
    F: ArrayLike,
    energy: str = "log2",
    flatten: str = "exp",
    max_anisotropy: Optional[float] = 50.0,
    seed: int = 0,
    init: Optional[ArrayLike] = None,
    **options: Any,
) -> Tuple[_F64, _Stats]: ...
def remesh(
    V: ArrayLike,
    F: ArrayLike,
    S: ArrayLike,
    level: int,
    normal_source: str = "vertex",
    quality: bool = True,
) -> Tuple[_F64, _Stats]: ...
def remesh_surface(
    V: ArrayLike,
    F: ArrayLike,
    level: int = 6,
    normals: str = "vertex",
    quality: bool = True,
    param: Optional[Dict[str, Any]] = None,
) -> Tuple[_F64, _F64, _Stats]: ...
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
) -> Tuple[_F64, _Stats]: ...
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
) -> Tuple[_F64, _Stats]: ...
def register_group(
    members: Sequence[Tuple[ArrayLike, ArrayLike, ArrayLike]],
    level: int = 5,
    max_rounds: int = ...,
    tol: float = ...,
    **pairwise: Any,
) -> Dict[str, Any]: ...
def distance(X: ArrayLike, Y: ArrayLike, group: str = "o3", kind: str = "riemannian") -> float: ...
def distance_matrix(
    clouds: Sequence[ArrayLike],
    group: str = "o3",
    kind: str = "riemannian",
    metric: str = "kendall",
    faces: Optional[ArrayLike] = None,
    coefficients: Coefficients = ...,
    reparametrize: bool = ...,
    **geodesic: Any,
) -> _F64: ...
def srnf(V: ArrayLike, F: ArrayLike) -> _F64: ...
def srnf_reparametrize(
    A: ArrayLike, B: ArrayLike, F: ArrayLike, group: str = "o3", options: Optional[Dict[str, Any]] = None
) -> Tuple[_F64, _Stats]: ...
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
) -> Tuple[float, _F64]: ...
def srnf_distance(A: ArrayLike, B: ArrayLike, F: ArrayLike, group: str = "so3") -> float: ...
def h2_norm2(q: ArrayLike, h: ArrayLike, F: ArrayLike, coefficients: Coefficients = "stretch") -> float: ...
def path_energy(path: ArrayLike, F: ArrayLike, coefficients: Coefficients = "stretch") -> float: ...
def path_energy_gradient(
    path: ArrayLike, F: ArrayLike, coefficients: Coefficients = "stretch"
) -> Tuple[float, _F64]: ...
def h2_geodesic(
    X: ArrayLike,
    Y: ArrayLike,
    F: ArrayLike,
    frames: int = ...,
    group: str = ...,
    coefficients: Coefficients = ...,
    tolerance: float = ...,
    max_iterations: int = ...,
    reparametrize: bool = ...,
    window: int = ...,
) -> Tuple[_F64, _Stats]: ...
def permanova(
    distances: ArrayLike, groups: Sequence[str], permutations: int = ..., seed: int = ...
) -> Dict[str, Any]: ...
def nearest_neighbour(distances: ArrayLike, groups: Sequence[str]) -> Dict[str, Any]: ...
def distance_block(
    rows: Sequence[ArrayLike],
    first_row: int,
    cols: Sequence[ArrayLike],
    first_col: int,
    group: str = "o3",
    kind: str = "riemannian",
) -> _F64: ...
def mean(
    clouds: Sequence[ArrayLike],
    group: str = "o3",
    method: str = "karcher",
    tol: float = ...,
    max_iter: int = ...,
    metric: str = "kendall",
    faces: Optional[ArrayLike] = None,
    coefficients: Coefficients = ...,
    frames: int = ...,
    reparametrize: bool = ...,
    frechet: bool = ...,
) -> Tuple[_F64, _Stats]: ...
def geodesic(
    X: ArrayLike,
    Y: ArrayLike,
    t: Union[float, Sequence[float], None] = None,
    group: str = "o3",
    metric: str = "kendall",
    faces: Optional[ArrayLike] = None,
    coefficients: Coefficients = ...,
    frames: int = ...,
    reparametrize: bool = ...,
) -> _F64: ...
def pca(clouds: Sequence[ArrayLike], group: str = "o3") -> _Stats: ...
def chain(
    meshes: Sequence[Tuple[ArrayLike, ArrayLike]],
    level: int = 5,
    param: Optional[Dict[str, Any]] = None,
    align: Optional[Dict[str, Any]] = None,
    normals: str = "vertex",
    register: Optional[Dict[str, Any]] = None,
) -> Tuple[List[Dict[str, _F64]], Mesh, _Stats]: ...
def ablate(
    meshes: Sequence[Tuple[ArrayLike, ArrayLike]],
    names: Optional[Sequence[str]] = None,
    energies: Sequence[str] = ...,
    flattens: Sequence[str] = ...,
    guards: Sequence[Optional[float]] = ...,
    remesh_level: Optional[int] = None,
    out: Optional[_PathLike] = None,
    remesh_terms: Sequence[Optional[Dict[str, float]]] = ...,
) -> _Stats: ...
def load_shapes(paths: Sequence[_PathLike], template: Optional[_PathLike] = None) -> Dict[str, Any]: ...
def k_level(points: int, faces: Optional[ArrayLike] = None) -> Optional[int]: ...
def rotation_recovery(
    V: ArrayLike, F: ArrayLike, S: ArrayLike, rotation: ArrayLike, level: int = 5, **options: Any
) -> _Stats: ...
def render(
    meshes: Sequence[Union[Tuple[ArrayLike, ArrayLike], Tuple[ArrayLike, ArrayLike, Optional[ArrayLike]]]],
    size: Optional[Tuple[int, int]] = None,
    columns: Optional[int] = None,
    view: Tuple[float, float] = (30.0, 20.0),
    up: str = "auto",
    wireframe: bool = False,
    labels: Optional[Sequence[Optional[str]]] = None,
    texture: Optional[str] = None,
    same_scale: bool = False,
    supersample: int = 2,
    out: Optional[_PathLike] = None,
) -> _U8: ...
def write_png(path: _PathLike, image: ArrayLike) -> None: ...
def bar_chart(
    path: _PathLike,
    title: str,
    categories: Sequence[str],
    series: Dict[str, Sequence[float]],
    y_label: str = "",
) -> None: ...
def scatter_chart(
    path: _PathLike,
    title: str,
    series: Dict[str, Tuple[Sequence[float], Sequence[float]]],
    x_label: str = "",
    y_label: str = "",
    log_x: bool = False,
    log_y: bool = False,
    legend: str = "upper-right",
) -> None: ...
def study(inputs: Sequence[_PathLike], out: _PathLike, client: Any = None, **options: Any) -> _Stats: ...
def defaults() -> Dict[str, Any]: ...
def two_sample_tests(
    points: Sequence[ArrayLike],
    mean: ArrayLike,
    faces: ArrayLike,
    groups: Sequence[str],
    permutations: int = ...,
    seed: int = ...,
    alpha: float = ...,
    tfce: Any = ...,
    scale: bool = ...,
    local_radius: Optional[float] = ...,
) -> _Stats: ...
def vertex_tests(
    clouds: Sequence[ArrayLike],
    faces: ArrayLike,
    groups: Sequence[str],
    group: str = "o3",
    permutations: int = ...,
    seed: int = ...,
    alpha: float = ...,
    tfce: Any = ...,
    scale: bool = ...,
    local_radius: Optional[float] = ...,
) -> _Stats: ...
def procrustes_coordinates(
    clouds: Sequence[ArrayLike], mean: ArrayLike, group: str = "o3", scale: bool = True
) -> Tuple[_F64, _F64]: ...
def tfce(values: ArrayLike, vertices: ArrayLike, faces: ArrayLike, h: float = 2.0, e: float = 1.0) -> _F64: ...
def bh_qvalues(p: ArrayLike) -> _F64: ...
def linear_model(
    responses: ArrayLike,
    design: Dict[str, Sequence[Any]],
    term: str,
    permutations: int = ...,
    seed: int = ...,
    alpha: float = ...,
) -> _Stats: ...
def adonis(
    distances: ArrayLike,
    design: Dict[str, Sequence[Any]],
    by: str = "sequential",
    permutations: int = ...,
    seed: int = ...,
) -> _Stats: ...
def model_quality(points: Sequence[ArrayLike], samples: int = ..., seed: int = ...) -> _Stats: ...
