"""What every validation script does first: stop with a one-line error (`die`), and import the
pinned reference stack or say how to install it (`require`). No third-party import here, so it
works before the stack is installed."""

from __future__ import annotations

import importlib
import sys


def die(msg: str, code: int = 2) -> None:
    """Prints `error: msg` on stderr and exits with `code` (2: bad usage or missing input)."""
    print(f"error: {msg}", file=sys.stderr)
    sys.exit(code)


def require(*names: str):
    """The modules `names`, imported; exits with the install command if one is missing."""
    try:
        return tuple(importlib.import_module(n) for n in names)
    except ImportError as exc:  # pragma: no cover
        die(f"{exc}. Install the pinned stack: pip install -r validation/requirements.txt")
