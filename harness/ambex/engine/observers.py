"""What gets recorded: values in memory as numpy arrays, and CSV + JSON files written as the run goes.

Files of a run survive its end however it comes: the rows go to the CSV in whole lines and the JSON says
how many there are and up to which time, also after a SIGKILL (see csvsink.py); a folder is written by
one run at a time (FolderLock); JSON is strict (a number that is not finite is written as null).
"""
from __future__ import annotations

import errno
import json
import math
import os
import struct
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .execution import Execution

CHUNK_ROWS = 2048


class Recorder:
    """Samples the recorded outputs of an Execution into chunks of rows (time first).

    With `keep` false the chunks go to the listeners only (the CSV) and are not kept: memory stays at one
    chunk whatever the length of the run, and `array()` has no rows.
    """

    def __init__(self, ex: Execution, keep: bool = True):
        self.columns = ["time"]
        self.units = {"time": "s"}
        self._copies = []  # (first column, numpy view of a buffer's recorded part, None) or (first column, buffer, k)
        self._addresses = []  # memory address per recorded column, for the native executor
        col = 1
        for rec in ex.recorded():
            k = len(rec.variables)
            for v, unit in zip(rec.variables, rec.units):
                self.columns.append(f"{rec.component}.{v}")
                self.units[f"{rec.component}.{v}"] = unit
            if rec.buffer.real_only:
                self._copies.append((col, rec.buffer.real_view()[:k], None))
                self._addresses += [rec.buffer.address(v) for v in rec.variables]
            else:
                self._copies.append((col, rec.buffer, k))
            col += k
        self.width = col
        self.keep = keep
        self.chunks: list[np.ndarray] = []
        self._chunk = np.empty((CHUNK_ROWS, self.width))
        self._row = 0
        self._flushed_rows = 0
        self._flushed_last_time = math.nan
        self.listeners: list = []

    def sample(self, t: float) -> None:
        row = self._chunk[self._row]
        row[0] = t
        for col, view, k in self._copies:
            if k is None:
                row[col:col + view.shape[0]] = view
            else:
                row[col:col + k] = [float(x) for x in view.values()[:k]]
        self._row += 1
        if self._row == CHUNK_ROWS:
            self.flush()

    @property
    def rows_recorded(self) -> int:
        return self._flushed_rows + self._row

    @property
    def last_time(self) -> float:
        if self._row:
            return float(self._chunk[self._row - 1, 0])
        return self._flushed_last_time

    @property
    def real_only(self) -> bool:
        return all(k is None for _, _, k in self._copies)

    def addresses(self) -> list[int]:
        """Memory address of every recorded column's value after time (Real-only records), for the native
        executor, which copies them into rows itself."""
        return list(self._addresses)

    def extend(self, rows: np.ndarray) -> None:
        """Append rows [time, values...] recorded elsewhere (the native executor)."""
        i = 0
        while i < rows.shape[0]:
            n = min(rows.shape[0] - i, CHUNK_ROWS - self._row)
            self._chunk[self._row:self._row + n] = rows[i:i + n]
            self._row += n
            i += n
            if self._row == CHUNK_ROWS:
                self.flush()

    def flush(self) -> None:
        if self._row:
            done = self._chunk[:self._row].copy() if self.keep else self._chunk[:self._row]
            if self.keep:
                self.chunks.append(done)
            self._flushed_rows += self._row
            self._flushed_last_time = float(done[-1, 0])
            self._row = 0
            for listener in self.listeners:
                listener.write_rows(done)

    def array(self) -> np.ndarray:
        return np.concatenate(self.chunks) if self.chunks else np.empty((0, self.width))


class FolderLock:
    """An exclusive lock on a results folder (flock of `<folder>/.ambex.lock`), so that two runs never write
    into the same folder. Released when every process holding it ends, SIGKILL included."""

    NAME = ".ambex.lock"

    def __init__(self, folder: Path):
        import fcntl
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.path = self.folder / self.NAME
        while True:
            self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                os.close(self.fd)
                if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                    raise FolderInUse(f"{self.folder} is in use by another run (its lock {self.NAME} is held); "
                                      "choose another --out or wait for that run to end") from None
                raise
            try:  # the holder before us removes the file when it is done: then lock the new one
                if os.stat(self.path).st_ino == os.fstat(self.fd).st_ino:
                    break
            except FileNotFoundError:
                pass
            os.close(self.fd)
        os.ftruncate(self.fd, 0)
        os.write(self.fd, f"{os.getpid()}\n".encode())

    def release(self) -> None:
        """Remove the lock file and unlock (a run killed before this leaves the file, which is harmless)."""
        if self.fd is not None:
            try:
                self.path.unlink()
            except OSError:
                pass
            os.close(self.fd)  # the lock goes with the last descriptor (the CSV writer process may hold one)
            self.fd = None


class FolderInUse(OSError):
    """The results folder is locked by another run."""


class CsvWriter:
    """Appends rows to `<name>.csv` and keeps `<name>.json` (units, FMUs, parameters, rows, completed) beside it.

    The writing is done by a child process (csvsink.py) fed through a pipe, so that a run killed at any
    moment, SIGKILL included, leaves whole rows and a JSON that counts them; if that process cannot be
    started the rows are written here, in whole lines, with the JSON updated at each flush.
    """

    def __init__(self, path: Path, columns: list[str], metadata: dict, lock: FolderLock | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.meta_path = self.path.with_suffix(".json")
        self.metadata = dict(metadata)
        with open(self.path, "w", newline="") as f:
            f.write(",".join(columns) + "\n")
        self.rows = 0
        self.last_time = None
        self._write_json(self._current())
        self._sink = None
        try:
            self._sink = subprocess.Popen(
                [sys.executable, "-I", str(Path(__file__).with_name("csvsink.py")), str(self.path),
                 str(self.meta_path)], stdin=subprocess.PIPE, start_new_session=True,
                pass_fds=(lock.fd,) if lock is not None and lock.fd is not None else ())
        except OSError:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        self._send(b"M", strict_json(self.metadata).encode())

    def _current(self) -> dict:
        return {**self.metadata, "rows": self.rows, "last_time": self.last_time}

    def _write_json(self, meta: dict) -> None:
        tmp = self.meta_path.with_suffix(".json.tmp")
        tmp.write_text(strict_json(meta))
        tmp.replace(self.meta_path)

    def _send(self, kind: bytes, body: bytes) -> None:
        if self._sink is not None:
            self._sink.stdin.write(kind + struct.pack("<Q", len(body)) + body)
            self._sink.stdin.flush()
        elif kind == b"R":
            view = memoryview(body)
            while view:
                view = view[os.write(self._fd, view):]
            self._write_json(self._current())
        else:
            self._write_json(self._current())

    def write_rows(self, rows: np.ndarray) -> None:
        # %.17g writes each double so that it reads back to the same bits; one write per chunk of whole lines.
        # (Not np.savetxt into a StringIO: that leaves reference cycles holding each chunk's text, freed only
        # by the next garbage collection, which a run that allocates little may not trigger for a long time.)
        line = ",".join(["%.17g"] * rows.shape[1]) + "\n"
        text = "".join([line % tuple(row) for row in rows.tolist()])
        self.rows += rows.shape[0]
        self.last_time = float(rows[-1, 0])
        self._send(b"R", text.encode())

    def write_metadata(self, **updates) -> None:
        self.metadata.update(updates)
        self._send(b"M", strict_json(self.metadata).encode())

    def close(self, **updates) -> None:
        self.metadata.update(updates)
        if self._sink is not None:
            if self._sink.poll() is None:
                self._send(b"F", strict_json(self.metadata).encode())
                self._sink.stdin.close()
                self._sink.wait()
            self._sink = None
            self._fd = None
        elif getattr(self, "_fd", None) is not None:
            os.close(self._fd)
            self._fd = None
        self._write_json(self._current())  # the same as the sink's last JSON; also if the sink was lost


def strict_json(obj, indent: int | None = 2) -> str:
    """JSON text of `obj` without the NaN/Infinity tokens Python writes by default: non-finite numbers
    become null; numpy scalars and arrays, paths and other objects become numbers, lists and strings."""
    return json.dumps(_finite(obj), indent=indent, allow_nan=False, default=_jsonable)


def _finite(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def _jsonable(value):
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return _finite(value.item())
    if isinstance(value, np.ndarray):
        return _finite(value.tolist())
    return str(value)


@dataclass
class Results:
    """A run's recorded values as numpy arrays by column name ("time", "Component.variable")."""

    columns: list[str]
    data: np.ndarray
    units: dict[str, str]
    metadata: dict = field(default_factory=dict)

    def __getitem__(self, column: str) -> np.ndarray:
        try:
            return self.data[:, self.columns.index(column)]
        except ValueError:
            raise KeyError(f"no recorded column {column!r}; recorded: {', '.join(self.columns)}") from None

    def __contains__(self, column: str) -> bool:
        return column in self.columns

    @property
    def time(self) -> np.ndarray:
        return self["time"]

    @property
    def completed(self) -> bool:
        return bool(self.metadata.get("completed"))

    def window(self, t_start: float, t_stop: float) -> "Results":
        """The rows with t_start <= time <= t_stop."""
        t = self.time
        keep = (t >= t_start - 1e-12) & (t <= t_stop + 1e-12)
        return Results(self.columns, self.data[keep], self.units, self.metadata)
