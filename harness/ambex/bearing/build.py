"""Build the ambex FMUs (and the default SSP system) from fmu_src/ with pythonfmu."""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import ambex_cache
import ambex_fmukit
import ambex_model

FMU_SRC = Path(ambex_model.__file__).resolve().parents[1]
REPO_ROOT = FMU_SRC.parent
DEFAULT_OUT = REPO_ROOT / "build" / "fmus"
REQUIREMENTS = "numpy>=1.26\nnumba>=0.59\n"


@dataclass(frozen=True)
class FmuSource:
    model_identifier: str
    script: str


FMUS = (
    FmuSource("BearingPedestal", "ambex_bearing_pedestal.py"),
    FmuSource("AmbActuator", "ambex_amb_actuator.py"),
    FmuSource("BiasCurrent", "ambex_bias_current.py"),
    FmuSource("Bearing", "ambex_bearing.py"),
    FmuSource("Pedestal", "ambex_pedestal.py"),
)


def build_fmu(source: FmuSource, out_dir: Path, *, shim: bool = True) -> Path:
    """Build one FMU into `out_dir` and return its path."""
    from pythonfmu import FmuBuilder

    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ambex_build_") as tmp:
        tmp = Path(tmp)
        # Copy the packages without caches so that the FMU carries sources only.
        packages = []
        for pkg in (Path(ambex_model.__file__).parent, Path(ambex_fmukit.__file__).parent):
            dest = tmp / pkg.name
            shutil.copytree(pkg, dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.so", "*.o", "*.c", "shim_build.py"))
            packages.append(dest)
        packages.append(Path(ambex_cache.__file__))  # the cache folder rule, imported by ambex_model._jit
        requirements = tmp / "requirements.txt"
        requirements.write_text(REQUIREMENTS)
        script = FMU_SRC / source.script
        fmu = FmuBuilder.build_FMU(script, dest=out_dir, project_files=[*packages, requirements])
    fmu = Path(fmu)
    if shim and sys.platform.startswith("linux"):
        from ..fmubuild.shim import install_shim_into_fmu
        install_shim_into_fmu(fmu, source.model_identifier)
        # pythonfmu's win64 library would report every error as fmi2OK (no shim there): not shipped.
        _drop_entries(fmu, "binaries/win64/")
    return fmu


def _drop_entries(fmu: Path, prefix: str) -> None:
    import zipfile

    with zipfile.ZipFile(fmu) as src:
        entries = [(info, src.read(info)) for info in src.infolist() if not info.filename.startswith(prefix)]
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as dst:
        for info, data in entries:
            dst.writestr(info, data)


STAMP = ".ambex-sources"


def source_digest() -> str:
    """A digest of everything that goes into the FMUs: fmu_src's sources, pythonfmu's version."""
    import hashlib

    import pythonfmu

    h = hashlib.sha256(pythonfmu.__version__.encode())
    for path in sorted(FMU_SRC.rglob("*")):
        if path.suffix in (".py", ".c") and "__pycache__" not in path.parts:
            h.update(str(path.relative_to(FMU_SRC)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def is_current(out_dir: Path = DEFAULT_OUT) -> bool:
    """Whether `out_dir` holds FMUs built by build_all from the present sources."""
    stamp = Path(out_dir) / STAMP
    return stamp.is_file() and stamp.read_text().strip() == source_digest()


def ensure_built(out_dir: Path = DEFAULT_OUT, quiet: bool = False) -> Path:
    """Build into `out_dir` unless it already holds FMUs of the present sources; returns out_dir."""
    out_dir = Path(out_dir)
    if not is_current(out_dir):
        if not quiet:
            why = "the sources changed since the last build" if (out_dir / STAMP).exists() else "not built yet"
            print(f"building the FMUs and systems into {out_dir} ({why})")
        build_all(out_dir, quiet=quiet)
    return out_dir


def build_all(out_dir: Path = DEFAULT_OUT, *, ssp: bool = True, quiet: bool = False) -> list[Path]:
    """Build every FMU and the systems `ambex.ssp` and `ambex-split.ssp` into `out_dir`."""
    out_dir = Path(out_dir)
    (out_dir / STAMP).unlink(missing_ok=True)  # a build that stops half way is not current
    built = []
    for source in FMUS:
        path = build_fmu(source, out_dir)
        built.append(path)
        if not quiet:
            print(f"built {path}")
    if ssp:
        from .systems import write_default_ssp, write_split_ssp
        for path in (write_default_ssp(out_dir), write_split_ssp(out_dir)):
            built.append(path)
            if not quiet:
                print(f"built {path}")
        (out_dir / STAMP).write_text(source_digest())
    return built


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ambex build", description="Build the ambex FMUs and SSP systems.")
    add_arguments(parser)
    return run(parser.parse_args(argv))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output folder (default: {DEFAULT_OUT})")
    parser.add_argument("--quiet", action="store_true", help="print nothing")


def run(args) -> int:
    build_all(args.out, quiet=args.quiet)
    return 0


def default_ssp_path(build_if_missing: bool = False, quiet: bool = True) -> Path:
    """build/fmus/ambex.ssp; with `build_if_missing`, (re)built first if absent or older than the sources."""
    if build_if_missing:
        ensure_built(DEFAULT_OUT, quiet=quiet)
    return DEFAULT_OUT / "ambex.ssp"
