"""Build the ambex FMUs and SSP systems from fmu_src/: the Python build (pythonfmu) into build/fmus/ and the
native build (C99, fmu_src/native/) into build/fmus/native/, with the same modelDescriptions but their GUIDs."""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import ambex_fmukit
import ambex_model

FMU_SRC = Path(ambex_model.__file__).resolve().parents[1]
REPO_ROOT = FMU_SRC.parent
DEFAULT_OUT = REPO_ROOT / "build" / "fmus"
NATIVE_SRC = FMU_SRC / "native"
NATIVE_SUBDIR = "native"  # the native build lives in <out>/native/, next to the Python one
BUILDS = ("python", "native")
DEFAULT_BUILD = "python"  # what `ambex run default`, `ambex paper` and load_system("default") use; see README
REQUIREMENTS = "numpy>=1.26\nnumba>=0.59\n"


@dataclass(frozen=True)
class FmuSource:
    model_identifier: str
    script: str
    native: tuple[str, ...] = ()  # the C files of fmu_src/native/ that make the native build


NATIVE_COMMON = ("ambex_fmi2.c", "physics.c")
FMUS = (
    FmuSource("BearingPedestal", "ambex_bearing_pedestal.py", (*NATIVE_COMMON, "plant.c", "bearing_pedestal.c")),
    FmuSource("AmbActuator", "ambex_amb_actuator.py", (*NATIVE_COMMON, "amb_actuator.c")),
    FmuSource("BiasCurrent", "ambex_bias_current.py", (*NATIVE_COMMON, "bias_current.c")),
    FmuSource("Bearing", "ambex_bearing.py", (*NATIVE_COMMON, "plant.c", "bearing.c")),
    FmuSource("Pedestal", "ambex_pedestal.py", (*NATIVE_COMMON, "pedestal.c")),
)


def build_dir(build: str = DEFAULT_BUILD, out_dir: Path | None = None) -> Path:
    """Where `build` ("python" or "native") puts its FMUs and SSPs under `out_dir` (default build/fmus)."""
    if build not in BUILDS:
        raise ValueError(f"build = {build!r} is outside its allowed range: one of {', '.join(BUILDS)}")
    out_dir = Path(DEFAULT_OUT if out_dir is None else out_dir)
    return out_dir if build == "python" else out_dir / NATIVE_SUBDIR


def python_model_description(source: FmuSource):
    """The modelDescription root the Python build of `source` ships (made by its slave class, as pythonfmu
    does), the template of the native build's."""
    import importlib.util

    script = FMU_SRC / source.script
    spec = importlib.util.spec_from_file_location(f"_ambex_md_{source.model_identifier}", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    slave = getattr(module, source.model_identifier)(instance_name="dummyInstance", resources=str(FMU_SRC))
    return slave.to_xml()


def build_native_fmu(source: FmuSource, out_dir: Path, *, reference: bool = False,
                     extra_flags: tuple[str, ...] = ()) -> Path:
    """Build the native (C) twin of `source` into `out_dir`; with `reference`, add its <model>_ref.csv.
    `extra_flags` go to the compiler (the tests build with AddressSanitizer)."""
    from ..fmubuild.native_fmu import add_reference_result, build_native_fmu as package

    fmu = package(source.model_identifier, [NATIVE_SRC / name for name in source.native],
                  python_model_description(source), out_dir, extra_flags=extra_flags)
    if reference:
        add_reference_result(fmu, source.model_identifier)
    return fmu


def build_fmu(source: FmuSource, out_dir: Path, *, shim: bool = True, reference: bool = False) -> Path:
    """Build one FMU (Python build) into `out_dir` and return its path; with `reference`, add its
    <model>_ref.csv (its DefaultExperiment simulated with fmpy) to documentation/."""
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
    if reference:
        from ..fmubuild.native_fmu import add_reference_result
        add_reference_result(fmu, source.model_identifier)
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
        if path.suffix in (".py", ".c", ".h") and "__pycache__" not in path.parts:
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
        # Without the reference results (a run of each FMU): `ambex build` writes those.
        build_all(out_dir, quiet=quiet, reference=False)
    return out_dir


def build_all(out_dir: Path = DEFAULT_OUT, *, ssp: bool = True, quiet: bool = False,
              reference: bool = True) -> list[Path]:
    """Build every FMU of both builds and the systems `ambex.ssp` and `ambex-split.ssp` of each: the Python
    build into `out_dir`, the native one into `out_dir`/native. `reference` adds each FMU's <model>_ref.csv."""
    out_dir = Path(out_dir)
    (out_dir / STAMP).unlink(missing_ok=True)  # a build that stops half way is not current
    built = []
    for build in BUILDS:
        folder = build_dir(build, out_dir)
        for source in FMUS:
            if build == "python":
                path = build_fmu(source, folder, reference=reference)
            else:
                path = build_native_fmu(source, folder, reference=reference)
            built.append(path)
            if not quiet:
                print(f"built {path}")
        if ssp:
            from .systems import write_default_ssp, write_split_ssp
            for path in (write_default_ssp(folder), write_split_ssp(folder)):
                built.append(path)
                if not quiet:
                    print(f"built {path}")
    if ssp:
        (out_dir / STAMP).write_text(source_digest())
    return built


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ambex build", description="Build the ambex FMUs and SSP systems.")
    add_arguments(parser)
    return run(parser.parse_args(argv))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output folder (default: {DEFAULT_OUT})")
    parser.add_argument("--quiet", action="store_true", help="print nothing")
    parser.add_argument("--no-reference", action="store_true",
                        help="skip the <model>_ref.csv reference results (each FMU's DefaultExperiment run once)")


def run(args) -> int:
    build_all(args.out, quiet=args.quiet, reference=not args.no_reference)
    return 0


def default_ssp_path(build_if_missing: bool = False, quiet: bool = True, build: str = DEFAULT_BUILD) -> Path:
    """build/fmus/ambex.ssp (native build: build/fmus/native/ambex.ssp); with `build_if_missing`, (re)built
    first if absent or older than the sources."""
    folder = build_dir(build)
    if build_if_missing:
        ensure_built(DEFAULT_OUT, quiet=quiet)
    return folder / "ambex.ssp"
