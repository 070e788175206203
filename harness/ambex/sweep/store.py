"""The result store of a sweep: one Parquet file per finished case, time series beside, sweep.json on top.

    OUT/sweep.json                  the study: design, system (FMU GUIDs, versions), settings, case ids
    OUT/cases/<case_id>.parquet     one row: parameters, features, status, error, wall time, worker
    OUT/series/<case_id>.parquet    the case's recorded time series (float64), when asked for

One file per case, written to a hidden temporary name and renamed into place, is what makes a killed sweep
safe: a case is in the dataset completely or not at all, and a rerun of a case replaces its row instead of
adding a second one. `OUT/cases` is a Parquet dataset: `pandas.read_parquet("OUT/cases")`,
`polars.read_parquet("OUT/cases/*.parquet")`, or `read_results(OUT)`.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

FORMAT = "ambex-sweep/1"

#: Columns every row has, before the parameters and the features.
BASE_COLUMNS = {
    "case_id": "string", "status": "string", "error": "string", "wall_time_s": "float64", "cpu_time_s": "float64",
    "simulation_wall_time_s": "float64", "worker": "string", "worker_pid": "int64", "finished": "string",
    "series_file": "string",
}
TYPES = ("float64", "int64", "bool", "string")


class StudyConflict(ValueError):
    """The output folder holds another study; the message says what differs."""


def _arrow_type(name: str):
    import pyarrow as pa
    return {"float64": pa.float64(), "int64": pa.int64(), "bool": pa.bool_(), "string": pa.string()}[name]


def type_of(value) -> str:
    """The column type of a parameter value (bool before int: a bool is an int in Python)."""
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int64"
    if isinstance(value, float):
        return "float64"
    return "string"


class ResultStore:
    """Reads and writes the files of one sweep folder; `columns` is {name: type} of a row, fixed per study."""

    def __init__(self, out_dir: Path | str, columns: dict[str, str] | None = None):
        self.out = Path(out_dir)
        self.meta_path = self.out / "sweep.json"
        self.cases_dir = self.out / "cases"
        self.series_dir = self.out / "series"
        self.columns = dict(columns or {})
        bad = {k: v for k, v in self.columns.items() if v not in TYPES}
        if bad:
            raise ValueError(f"column types must be one of {TYPES}: {bad}")

    # ------------------------------------------------------------------ the study
    def read_meta(self) -> dict | None:
        try:
            return json.loads(self.meta_path.read_text())
        except FileNotFoundError:
            return None

    def check_folder(self, identity: dict) -> None:
        """Refuse (StudyConflict) a folder that holds another study or something that is not a sweep.

        `identity` is what makes two studies the same one (system content, design, settings, features):
        a rerun with the same identity continues the study.
        """
        if not self.out.exists():
            return
        if not self.out.is_dir():
            raise StudyConflict(f"{self.out} is a file, not a folder")
        try:
            meta = self.read_meta()
        except (OSError, ValueError) as exc:
            raise StudyConflict(f"{self.out}/sweep.json cannot be read ({exc}); not touching the folder") from None
        if meta is None:
            if any(self.out.iterdir()):
                raise StudyConflict(f"{self.out} is not empty and has no sweep.json: not a sweep folder, "
                                    "choose another --out")
            return
        if meta.get("format") != FORMAT:
            raise StudyConflict(f"{self.out}/sweep.json is of format {meta.get('format')!r}, not {FORMAT!r}")
        theirs = meta.get("identity", {})
        differs = [f"{key} ({_short(theirs.get(key))} there, {_short(identity.get(key))} here)"
                   for key in sorted(set(theirs) | set(identity)) if theirs.get(key) != identity.get(key)]
        if differs:
            raise StudyConflict(f"{self.out} holds another study: {'; '.join(differs)}; choose another --out")

    def write_meta(self, meta: dict) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        meta = {"format": FORMAT, **meta}
        tmp = self.out / ".sweep.json.tmp"
        tmp.write_text(json.dumps(meta, indent=2, default=str))
        os.replace(tmp, self.meta_path)

    # ------------------------------------------------------------------ cases
    def remove_leftovers(self) -> None:
        """Delete the hidden temporary files a killed sweep left half-written (never a finished case)."""
        for folder in (self.cases_dir, self.series_dir):
            if folder.is_dir():
                for tmp in folder.glob(".*.tmp"):
                    tmp.unlink(missing_ok=True)

    def statuses(self) -> dict[str, str]:
        """case_id -> status of every case on disk."""
        if not self.cases_dir.is_dir():
            return {}
        import pyarrow.parquet as pq
        out = {}
        for path in self.cases_dir.glob("*.parquet"):
            table = pq.read_table(path, columns=["case_id", "status"])
            for cid, status in zip(table["case_id"].to_pylist(), table["status"].to_pylist()):
                out[cid] = status
        return out

    def write_case(self, row: dict, series: dict | None = None) -> None:
        """Write one finished case (and its series first, so a row on disk always has its series)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        cid = row["case_id"]
        row = dict(row)
        if series:
            self.series_dir.mkdir(parents=True, exist_ok=True)
            table = pa.table({k: pa.array(v, type=pa.float64()) for k, v in series.items()})
            final = self.series_dir / f"{cid}.parquet"
            _atomic_write(final, lambda p: pq.write_table(table, p))
            row["series_file"] = str(final.relative_to(self.out))
        columns = {**BASE_COLUMNS, **self.columns}
        schema = pa.schema([(name, _arrow_type(kind)) for name, kind in columns.items()])
        table = pa.Table.from_pylist([{name: _cell(row.get(name), kind) for name, kind in columns.items()}],
                                     schema=schema)
        self.cases_dir.mkdir(parents=True, exist_ok=True)
        _atomic_write(self.cases_dir / f"{cid}.parquet", lambda p: pq.write_table(table, p))


def read_results(out_dir: Path | str):
    """All case rows of a sweep folder as a pandas DataFrame (empty if no case finished yet)."""
    import pandas as pd

    cases = Path(out_dir) / "cases"
    if not cases.is_dir() or not any(cases.glob("*.parquet")):
        return pd.DataFrame(columns=list(BASE_COLUMNS))
    return pd.read_parquet(cases)


def read_series(out_dir: Path | str, case_id: str):
    """The time series of one case as a pandas DataFrame (float64 columns, "time" first)."""
    import pandas as pd
    return pd.read_parquet(Path(out_dir) / "series" / f"{case_id}.parquet")


def _cell(value, kind: str):
    if value is None:
        return None
    if kind == "float64":
        return float(value)
    if kind == "int64":
        return int(value)
    if kind == "bool":
        return bool(value)
    return str(value)


def _atomic_write(final: Path, write) -> None:
    # A leading dot: pyarrow's and polars' dataset readers skip hidden files, so a file being written (or
    # left half-written by a kill) is never read as a case.
    tmp = final.with_name(f".{final.name}.{os.getpid()}.tmp")
    write(tmp)
    os.replace(tmp, final)


def _short(value, limit: int = 80) -> str:
    text = json.dumps(value, sort_keys=True, default=str)
    return text if len(text) <= limit else text[:limit - 3] + "..."
