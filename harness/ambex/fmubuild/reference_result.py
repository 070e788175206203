"""An FMU's own reference result (the Reference-FMUs convention): its DefaultExperiment simulated by fmpy,
stored in the FMU as documentation/<model>_ref.csv, so that an importer can check its run against it."""
from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path

from .zips import entry_like, rewrite_zip


def add_reference_result(fmu: Path, model_identifier: str) -> Path:
    """Simulate `fmu`'s DefaultExperiment with fmpy and store every output as documentation/<model>_ref.csv.

    The Reference-FMUs convention: an importer checks its own run against the FMU's reference.
    """
    import fmpy
    from fmpy.util import write_csv

    md = fmpy.read_model_description(str(fmu))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    de = md.defaultExperiment
    result = fmpy.simulate_fmu(str(fmu), start_time=float(de.startTime or 0.0), stop_time=float(de.stopTime),
                               output_interval=float(de.stepSize), output=outputs)
    with tempfile.TemporaryDirectory(prefix="ambex_ref_") as tmp:
        csv = Path(tmp) / f"{model_identifier}_ref.csv"
        write_csv(str(csv), result)
        _replace_entry(fmu, f"documentation/{csv.name}", csv.read_bytes())
    return fmu


def _replace_entry(fmu: Path, name: str, data: bytes) -> None:
    """`fmu` with the entry `name` holding `data` (added after modelDescription.xml if it is new)."""
    with zipfile.ZipFile(fmu) as z:
        exists = name in z.namelist()

    def transform(info, payload):
        if info.filename == name:
            yield entry_like(info, name), data
            return
        yield info, payload
        if not exists and info.filename == "modelDescription.xml":
            new = entry_like(info, name)
            new.compress_type = zipfile.ZIP_DEFLATED
            yield new, data
    rewrite_zip(fmu, transform)
