"""The one folder where ambex keeps what it compiles (numba kernels inside the FMUs, the master's native
executor): $AMBEX_CACHE_DIR if set, else $XDG_CACHE_HOME/ambex, else ~/.cache/ambex.

A top-level module of its own because both sides need it and neither may import the other: it is bundled
into every FMU next to ambex_model (which runs without the ambex harness), and the harness's engine (which
must not import the physics) imports it from the installed distribution.
"""
from __future__ import annotations

import os
from pathlib import Path


def cache_root() -> Path:
    explicit = os.environ.get("AMBEX_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ambex"
