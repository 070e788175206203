"""Rewrite a zip archive (an FMU, an SSP) in place, entry by entry."""
from __future__ import annotations

import os
import tempfile
import zipfile
from pathlib import Path
from typing import Callable, Iterable

Transform = Callable[[zipfile.ZipInfo, bytes], Iterable[tuple[zipfile.ZipInfo, bytes]]]


def entry_like(info: zipfile.ZipInfo, name: str, *, mode: int | None = None) -> zipfile.ZipInfo:
    """A new entry `name` with the date and compression of `info` (and Unix `mode` if given)."""
    new = zipfile.ZipInfo(name, date_time=info.date_time)
    new.compress_type = info.compress_type
    new.external_attr = (0o100000 | mode) << 16 if mode is not None else info.external_attr
    return new


def rewrite_zip(path: Path, transform: Transform) -> Path:
    """Replace each entry of the archive `path` by the (entry, data) pairs `transform(info, data)` yields,
    in order (nothing: the entry is dropped), deflated. The archive is replaced atomically, only when all
    went well."""
    path = Path(path)
    fd, tmp_name = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(path) as zin, zipfile.ZipFile(tmp_name, "w") as zout:
            for info in zin.infolist():
                for new_info, data in transform(info, zin.read(info.filename)):
                    new_info.compress_type = zipfile.ZIP_DEFLATED  # pythonfmu stores its entries uncompressed
                    zout.writestr(new_info, data)
        os.chmod(tmp_name, os.stat(path).st_mode & 0o777)  # mkstemp made it private
        os.replace(tmp_name, path)
    finally:
        if os.path.exists(tmp_name):
            os.unlink(tmp_name)
    return path
