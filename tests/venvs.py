"""Fresh virtual environments holding only chosen distributions (and what they require), without ambex.

Installing numpy, numba and fmpy with pip takes most of a minute; here the environment's site-packages
gets links to the distributions this test run already has installed (their files and dist-info, found
through importlib.metadata), which is the same content pip would put there, in a second.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path


def _closure(names) -> dict[str, object]:
    found: dict[str, object] = {}
    todo = list(names)
    while todo:
        name = re.split(r"[<>=!~;\[ (]", todo.pop(), maxsplit=1)[0].strip().lower().replace("_", "-")
        if not name or name in found:
            continue
        try:
            dist = distribution(name)
        except PackageNotFoundError:
            continue
        found[name] = dist
        todo += [r for r in (dist.requires or ()) if "extra ==" not in r]
    return found


def make_venv(where: Path, distributions: list[str]) -> Path:
    """A virtual environment at `where` with `distributions` (and their requirements); its python."""
    where = Path(where)
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(where)], check=True)
    python = where / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    for dist in _closure(distributions).values():
        tops = {Path(str(f)).parts[0] for f in dist.files or ()}
        for top in sorted(tops - {"..", "__pycache__"}):
            src = Path(dist.locate_file(top))  # wherever this run's environment has it
            if src.exists() and not (site / top).exists():
                os.symlink(src, site / top)
    return python
