"""Build the ambex FMUs and SSP systems from fmu_src/: the Python build (pythonfmu) into build/fmus/ and the
native build (C99, fmu_src/native/) into build/fmus/native/, with the same modelDescriptions but their GUIDs.

Where they go by default: in a source checkout (fmu_src/ next to pyproject.toml) `<checkout>/build/fmus`,
wherever the command runs; in a normal install (the sources in site-packages) `./build/fmus` under the
current directory. `ambex build --out DIR` (and `ambex paper --system DIR/ambex.ssp`) choose another folder.
"""
from __future__ import annotations

import argparse
import re
from dataclasses import dataclass
from pathlib import Path

import ambex_cache
import ambex_fmukit
import ambex_model

# fmu_src/ of a checkout, or site-packages of an install: the wrapper scripts sit next to ambex_model.
FMU_SRC = Path(ambex_model.__file__).resolve().parents[1]
# The distributions an FMU needs at run time; their version specifiers come from pyproject.toml.
FMU_REQUIRED = ("numpy",)
FMU_RECOMMENDED = {"numba": "without it the model runs as plain Python, 7-130x slower"}


def native_sources() -> Path:
    """fmu_src/native of a checkout, or where an install put those C files (pyproject's data-files)."""
    import sysconfig

    checkout = FMU_SRC / "native"
    return checkout if checkout.is_dir() else Path(sysconfig.get_paths()["data"]) / "share" / "ambex" / "native"


NATIVE_SRC = native_sources()
NATIVE_SUBDIR = "native"  # the native build lives in <out>/native/, next to the Python one
BUILDS = ("python", "native")
DEFAULT_BUILD = "python"  # what `ambex run default`, `ambex paper` and load_system("default") use; see README


def source_checkout() -> Path | None:
    """The checkout these sources belong to, or None for a normal (non-editable) install."""
    root = FMU_SRC.parent
    return root if FMU_SRC.name == "fmu_src" and (root / "pyproject.toml").is_file() else None


def default_out_dir() -> Path:
    """build/fmus of the checkout, or of the current directory when installed (see the module docstring)."""
    return (source_checkout() or Path.cwd()) / "build" / "fmus"


@dataclass(frozen=True)
class FmuSource:
    model_identifier: str
    script: str
    native: tuple[str, ...] = ()  # the C files of fmu_src/native/ that make the native build (none: no native build)


NATIVE_COMMON = ("ambex_fmi2.c", "physics.c")
FMUS = (
    FmuSource("BearingPedestal", "ambex_bearing_pedestal.py", (*NATIVE_COMMON, "plant.c", "bearing_pedestal.c")),
    FmuSource("AmbActuator", "ambex_amb_actuator.py", (*NATIVE_COMMON, "amb_actuator.c")),
    FmuSource("BiasCurrent", "ambex_bias_current.py", (*NATIVE_COMMON, "bias_current.c")),
    FmuSource("Bearing", "ambex_bearing.py", (*NATIVE_COMMON, "plant.c", "bearing.c")),
    FmuSource("Pedestal", "ambex_pedestal.py", (*NATIVE_COMMON, "plant.c", "pedestal.c")),
    # Python only (no native build): the example controllers of the controller slot.
    FmuSource("PdController", "ambex_pd_controller.py"),
    FmuSource("AmbExciter", "ambex_amb_exciter.py"),
    # Not in the shipped systems: the example of a replacement in the README (--replace BiasCurrent=...).
    FmuSource("ExampleController", "ambex_example_controller.py", (*NATIVE_COMMON, "example_controller.c")),
)


NATIVE_FMUS = tuple(s for s in FMUS if s.native)


def build_dir(build: str = DEFAULT_BUILD, out_dir: Path | None = None) -> Path:
    """Where `build` ("python" or "native") puts its FMUs and SSPs under `out_dir` (default_out_dir())."""
    if build not in BUILDS:
        raise ValueError(f"build = {build!r} is outside its allowed range: one of {', '.join(BUILDS)}")
    out_dir = Path(out_dir) if out_dir is not None else default_out_dir()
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
    from ..fmubuild.native_fmu import build_native_fmu as package
    from ..fmubuild.reference_result import add_reference_result

    if not source.native:
        raise ValueError(f"{source.model_identifier} has no native build")
    fmu = package(source.model_identifier, [NATIVE_SRC / name for name in source.native],
                  python_model_description(source), out_dir, extra_flags=extra_flags)
    if reference:
        add_reference_result(fmu, source.model_identifier)
    return fmu


def declared_requirements(names) -> dict[str, str]:
    """{name: specifier} of `names` as ambex's own requirements (pyproject.toml) state them."""
    from importlib.metadata import requires

    found = {}
    for spec in requires("ambex") or ():
        if ";" in spec:  # extras and markers are not the FMU's business
            continue
        name = re.split(r"[<>=!~ \[]", spec, maxsplit=1)[0].strip().lower()
        if name in names:
            found[name] = spec.replace(" ", "")
    missing = set(names) - set(found)
    if missing:
        raise RuntimeError(f"pyproject.toml does not list {sorted(missing)} in ambex's dependencies")
    return found


def build_fmu(source: FmuSource, out_dir: Path, *, shim: bool = True, reference: bool = False) -> Path:
    """Build one FMU (Python build) into `out_dir` and return its path; with `reference`, add its
    <model>_ref.csv (its DefaultExperiment simulated with fmpy) to documentation/."""
    from ..fmubuild.builder import build_fmu as build

    required = declared_requirements(FMU_REQUIRED)
    recommended = declared_requirements(FMU_RECOMMENDED)
    fmu = build(FMU_SRC / source.script, out_dir, packages=bundled_packages(),
                required=list(required.values()),
                recommended={recommended[name]: why for name, why in FMU_RECOMMENDED.items()}, shim=shim)
    if reference:
        from ..fmubuild.reference_result import add_reference_result
        add_reference_result(fmu, source.model_identifier)
    return fmu


def bundled_packages() -> list[Path]:
    """The packages every ambex FMU carries: the physics, the FMU kit and the cache folder rule (a module)."""
    return [Path(ambex_model.__file__).parent, Path(ambex_fmukit.__file__).parent, Path(ambex_cache.__file__)]


STAMP = ".ambex-sources"


def bundled_sources() -> list[Path]:
    """Every source file that goes into the FMUs: the wrapper scripts, the physics, the FMU kit, the cache rule."""
    files = [FMU_SRC / s.script for s in FMUS] + [Path(ambex_cache.__file__).resolve()]
    for pkg in (Path(ambex_model.__file__).parent, Path(ambex_fmukit.__file__).parent):
        files += [p for p in pkg.rglob("*") if p.suffix in (".py", ".c") and "__pycache__" not in p.parts]
    return sorted(files)


def native_bundled_sources() -> list[Path]:
    """The C files and headers of the native build (in a checkout or where an install put them)."""
    return sorted(p for p in NATIVE_SRC.iterdir() if p.suffix in (".c", ".h"))


def source_digest() -> str:
    """A digest of everything that goes into the FMUs (bundled_sources) and of pythonfmu's version."""
    import hashlib

    import pythonfmu

    h = hashlib.sha256(pythonfmu.__version__.encode())
    h.update(repr(declared_requirements((*FMU_REQUIRED, *FMU_RECOMMENDED))).encode())
    for path in bundled_sources():
        h.update(str(path.relative_to(FMU_SRC)).encode())
        h.update(path.read_bytes())
    for path in native_bundled_sources():
        h.update(f"native/{path.name}".encode())
        h.update(path.read_bytes())
    tools = Path(__file__).resolve().parents[1] / "fmubuild"  # the builder and the shim
    for path in sorted(tools.rglob("*")):
        if path.suffix in (".py", ".c") and "__pycache__" not in path.parts:
            h.update(str(path.relative_to(tools)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def is_current(out_dir: Path) -> bool:
    """Whether `out_dir` holds FMUs built by build_all from the present sources."""
    stamp = Path(out_dir) / STAMP
    return stamp.is_file() and stamp.read_text().strip() == source_digest()


def ensure_built(out_dir: Path | None = None, quiet: bool = False) -> Path:
    """Build into `out_dir` unless it already holds FMUs of the present sources; returns out_dir."""
    out_dir = Path(out_dir) if out_dir is not None else default_out_dir()
    if not is_current(out_dir):
        if not quiet:
            why = "the sources changed since the last build" if (out_dir / STAMP).exists() else "not built yet"
            print(f"building the FMUs and systems into {out_dir} ({why})")
        # Without the reference results (a run of each FMU): `ambex build` writes those.
        build_all(out_dir, quiet=quiet, reference=False)
    return out_dir


def build_all(out_dir: Path | None = None, *, ssp: bool = True, quiet: bool = False,
              reference: bool = True) -> list[Path]:
    """Build every FMU of both builds and the systems `ambex.ssp` and `ambex-split.ssp` of each: the Python
    build into `out_dir` (default_out_dir()), the native one into `out_dir`/native. `reference` adds each FMU's
    <model>_ref.csv."""
    out_dir = Path(out_dir) if out_dir is not None else default_out_dir()
    (out_dir / STAMP).unlink(missing_ok=True)  # a build that stops half way is not current
    built = []
    for build in BUILDS:
        folder = build_dir(build, out_dir)
        for source in (FMUS if build == "python" else NATIVE_FMUS):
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
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default: build/fmus of the source checkout, or of the current "
                             "directory when ambex is installed from a wheel)")
    parser.add_argument("--quiet", action="store_true", help="print nothing")
    parser.add_argument("--no-reference", action="store_true",
                        help="skip the <model>_ref.csv reference results (each FMU's DefaultExperiment run once)")


def run(args) -> int:
    build_all(args.out, quiet=args.quiet, reference=not args.no_reference)
    return 0


def default_ssp_path(build_if_missing: bool = False, quiet: bool = True, build: str = DEFAULT_BUILD) -> Path:
    """ambex.ssp in default_out_dir() (native build: in its native/ folder); with `build_if_missing`, (re)built
    first if absent or older than the sources."""
    folder = build_dir(build)
    if build_if_missing:
        ensure_built(default_out_dir(), quiet=quiet)
    return folder / "ambex.ssp"
