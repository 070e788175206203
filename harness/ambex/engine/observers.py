"""What gets recorded: values in memory as numpy arrays, and CSV + JSON files written as the run goes."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .execution import Execution

CHUNK_ROWS = 2048


class Recorder:
    """Samples the recorded outputs of an Execution into chunks of rows (time first)."""

    def __init__(self, ex: Execution):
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
        self.chunks: list[np.ndarray] = []
        self._chunk = np.empty((CHUNK_ROWS, self.width))
        self._row = 0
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
        return sum(c.shape[0] for c in self.chunks) + self._row

    @property
    def last_time(self) -> float:
        if self._row:
            return float(self._chunk[self._row - 1, 0])
        return float(self.chunks[-1][-1, 0])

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
            done = self._chunk[:self._row].copy()
            self.chunks.append(done)
            self._row = 0
            for listener in self.listeners:
                listener.write_rows(done)

    def array(self) -> np.ndarray:
        return np.concatenate(self.chunks) if self.chunks else np.empty((0, self.width))


class CsvWriter:
    """Appends rows to `<name>.csv` and keeps `<name>.json` (units, FMUs, parameters, completed) beside it."""

    def __init__(self, path: Path, columns: list[str], metadata: dict):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.meta_path = self.path.with_suffix(".json")
        self.metadata = dict(metadata)
        self._file = open(self.path, "w", newline="")
        self._file.write(",".join(columns) + "\n")
        self._file.flush()
        self.rows = 0
        self.write_metadata()

    def write_rows(self, rows: np.ndarray) -> None:
        # %.17g writes each double so that it reads back to the same bits.
        np.savetxt(self._file, rows, fmt="%.17g", delimiter=",")
        self._file.flush()
        self.rows += rows.shape[0]

    def write_metadata(self, **updates) -> None:
        self.metadata.update(updates)
        self.metadata["rows"] = self.rows
        tmp = self.meta_path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(self.metadata, indent=2, default=_jsonable))
        tmp.replace(self.meta_path)

    def close(self, **updates) -> None:
        if not self._file.closed:
            self._file.flush()
            self._file.close()
        self.write_metadata(**updates)


def _jsonable(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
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
