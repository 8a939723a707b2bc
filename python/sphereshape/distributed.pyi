"""Type stubs of `sphereshape.distributed` (checked by `python -m mypy.stubtest sphereshape`):
the Kendall distance matrix in tiles and the parametrizations as tasks on a Dask cluster."""

import os
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__all__ = ["MAX_BLOCK", "default_block", "distance_matrix", "param_many"]

Cloud = Union[str, os.PathLike[str], np.ndarray]

MAX_BLOCK: int

def default_block(k: int, workers: int) -> int: ...
def distance_matrix(
    clouds: Sequence[Cloud],
    client: Any = None,
    group: str = "o3",
    block: Optional[int] = None,
    kind: str = "riemannian",
) -> npt.NDArray[np.float64]: ...
def param_many(
    paths: Sequence[Union[str, os.PathLike[str]]],
    out_dir: Union[str, os.PathLike[str]],
    client: Any = None,
    **options: Any,
) -> List[Dict[str, Any]]: ...
