"""Type stubs of the compiled module `sphereshape._sphereshape` (pyo3). Use the functions of the
package `sphereshape`, which take keyword options and return dicts; these take options as JSON
text and return statistics as JSON text."""

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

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
    "read_groups_csv",
    "mean",
    "geodesic",
    "pca",
    "srnf",
    "srnf_distance",
    "h2_norm2",
    "path_energy",
    "path_energy_gradient",
    "h2_geodesic",
    "h2_mean",
    "metric_distance_matrix",
    "srnf_reparametrize",
    "srnf_step_objective",
    "render",
    "write_png",
    "bar_chart",
    "scatter_chart",
    "chain",
    "ablate",
    "load_shapes",
    "k_level",
    "rotation_recovery",
    "default_options",
    "expand_inputs",
    "study",
    "study_members",
    "study_finish",
    "param_cached",
    "distance_block",
    "two_sample_tests",
    "vertex_tests",
    "procrustes_coordinates",
    "tfce",
    "bh_qvalues",
    "linear_model",
    "adonis",
    "model_quality",
]

__version__: str

class SphereshapeError(ValueError): ...
class MeshFileError(OSError): ...

_F64 = npt.NDArray[np.float64]
_I64 = npt.NDArray[np.int64]
_U8 = npt.NDArray[np.uint8]

def read_mesh(path: str) -> Tuple[_F64, _I64]: ...
def write_mesh(path: str, v: _F64, f: _I64) -> None: ...
def check(v: _F64, f: _I64) -> str: ...
def decimate(v: _F64, f: _I64, vertices: int) -> Tuple[Tuple[_F64, _I64], str]: ...
def icosphere(level: int) -> Tuple[_F64, _I64]: ...
def vertex_distortion(v: _F64, f: _I64, s: _F64) -> Tuple[_F64, _F64, _F64]: ...
def parametrize(v: _F64, f: _I64, options: str, init: Optional[_F64] = None) -> Tuple[_F64, str]: ...
def remesh(
    v: _F64, f: _I64, s: _F64, level: int, normal_source: str = "vertex", quality: bool = True
) -> Tuple[_F64, _F64, str]: ...
def remesh_surface(v: _F64, f: _I64, options: str) -> Tuple[_F64, _F64, _F64, str]: ...
def align(
    va: _F64, fa: _I64, sa: _F64, vb: _F64, fb: _I64, sb: _F64, options: str, ground_truth: bool = False
) -> Tuple[_F64, str]: ...
def register(
    va: _F64, fa: _I64, sa: _F64, vb: _F64, fb: _I64, sb: _F64, options: str, ground_truth: bool = False
) -> Tuple[_F64, str]: ...
def register_group(
    members: Sequence[Tuple[_F64, _I64, _F64]], options: str
) -> Tuple[List[_F64], _F64, _F64, str]: ...
def distance(x: _F64, y: _F64, group: str = "o3", kind: str = "riemannian") -> float: ...
def distance_matrix(clouds: Sequence[_F64], group: str = "o3", kind: str = "riemannian") -> _F64: ...
def permanova(distances: _F64, groups: Sequence[str], options: str = "{}") -> str: ...
def read_groups_csv(path: str) -> Dict[str, str]: ...
def nearest_neighbour(distances: _F64, groups: Sequence[str]) -> str: ...
def mean(clouds: Sequence[_F64], group: str = "o3", method: str = "karcher", options: str = "{}") -> Tuple[_F64, str]: ...
def geodesic(x: _F64, y: _F64, ts: Sequence[float], group: str = "o3") -> Tuple[_F64, float]: ...
def pca(clouds: Sequence[_F64], group: str = "o3") -> Tuple[_F64, _F64, str]: ...
def srnf(v: _F64, f: _I64) -> _F64: ...
def srnf_distance(a: _F64, b: _F64, f: _I64, group: str = "so3") -> float: ...
def h2_norm2(q: _F64, h: _F64, f: _I64, coefficients: str = "stretch") -> float: ...
def path_energy(path: _F64, f: _I64, coefficients: str = "stretch") -> float: ...
def path_energy_gradient(path: _F64, f: _I64, coefficients: str = "stretch") -> Tuple[float, _F64]: ...
def h2_geodesic(x: _F64, y: _F64, f: _I64, options: str = "{}") -> Tuple[_F64, str]: ...
def h2_mean(clouds: Sequence[_F64], f: _I64, options: str = "{}") -> Tuple[_F64, str]: ...
def metric_distance_matrix(
    clouds: Sequence[_F64], f: Optional[_I64], metric: str, group: str = "o3", options: str = "{}"
) -> _F64: ...
def srnf_reparametrize(
    a: _F64, b: _F64, f: _I64, group: str = "o3", options: Optional[str] = None
) -> Tuple[_F64, _F64, str]: ...
def srnf_step_objective(
    a: _F64,
    f: _I64,
    bv: _F64,
    bf: _I64,
    bs: _F64,
    base: _F64,
    degree: int,
    lam: float,
    c: Sequence[float],
    group: str = "so3",
) -> Tuple[float, List[float]]: ...
def render(
    panels: Sequence[Tuple[_F64, _I64, Optional[_F64], Optional[str], Optional[bool]]],
    options: str,
    texture: Optional[str] = None,
) -> _U8: ...
def write_png(path: str, image: _U8) -> None: ...
def bar_chart(
    path: str, title: str, categories: Sequence[str], series: Sequence[Tuple[str, Sequence[float]]], y_label: str = ""
) -> None: ...
def scatter_chart(
    path: str, title: str, series: Sequence[Tuple[str, Sequence[float], Sequence[float]]], x_label: str = "",
    y_label: str = "", log_x: bool = False, log_y: bool = False, legend: str = "upper-right"
) -> None: ...
def chain(
    meshes: Sequence[Tuple[_F64, _I64]], options: str
) -> Tuple[List[Tuple[_F64, _F64, _F64, _F64, Optional[_F64]]], Tuple[_F64, _I64], str]: ...
def ablate(
    meshes: Sequence[Tuple[_F64, _I64]], names: Sequence[str], options: str, out: Optional[str] = None
) -> str: ...
def load_shapes(
    paths: Sequence[str], template: Optional[str] = None
) -> Tuple[List[str], _F64, Optional[_I64], float, Optional[int]]: ...
def k_level(points: int, faces: Optional[_I64] = None) -> Optional[int]: ...
def rotation_recovery(v: _F64, f: _I64, s: _F64, rotation: Sequence[Sequence[float]], options: str) -> str: ...
def default_options() -> str: ...
def distance_block(
    rows: Sequence[_F64], first_row: int, cols: Sequence[_F64], first_col: int, group: str = "o3",
    kind: str = "riemannian"
) -> _F64: ...
def expand_inputs(paths: Sequence[str]) -> List[str]: ...
def study(inputs: Sequence[str], out: str, options: str) -> str: ...
def study_members(inputs: Sequence[str], out: str, options: str) -> Tuple[str, List[str]]: ...
def study_finish(out: str, options: str, members: str, distances: _F64) -> str: ...
def param_cached(path: str, cache: str, options: str) -> Tuple[str, str]: ...
def two_sample_tests(
    points: Sequence[_F64],
    mean: _F64,
    faces: npt.NDArray[np.int64],
    groups: Sequence[str],
    options: str = "{}",
) -> str: ...
def vertex_tests(
    clouds: Sequence[_F64],
    faces: npt.NDArray[np.int64],
    groups: Sequence[str],
    group: str = "o3",
    options: str = "{}",
) -> str: ...
def procrustes_coordinates(
    clouds: Sequence[_F64], mean: _F64, group: str = "o3", scale: bool = True
) -> Tuple[_F64, _F64]: ...
def tfce(
    values: Sequence[float],
    vertices: _F64,
    faces: npt.NDArray[np.int64],
    h: float = 2.0,
    e: float = 1.0,
) -> List[float]: ...
def bh_qvalues(p: Sequence[float]) -> List[float]: ...
def linear_model(responses: _F64, design: str, term: str, options: str = "{}") -> str: ...
def adonis(distances: _F64, design: str, by: str = "sequential", options: str = "{}") -> str: ...
def model_quality(points: Sequence[_F64], options: str = "{}") -> str: ...
