"""Build the ambex FMUs (and the default SSP system) from fmu_src/ with pythonfmu.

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
FMU_RECOMMENDED = {"numba": "without it the model runs as plain Python, 7-25x slower"}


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


FMUS = (
    FmuSource("BearingPedestal", "ambex_bearing_pedestal.py"),
    FmuSource("AmbActuator", "ambex_amb_actuator.py"),
    FmuSource("BiasCurrent", "ambex_bias_current.py"),
    FmuSource("Bearing", "ambex_bearing.py"),
    FmuSource("Pedestal", "ambex_pedestal.py"),
    FmuSource("PdController", "ambex_pd_controller.py"),
    FmuSource("AmbExciter", "ambex_amb_exciter.py"),
    # Not in the shipped systems: the example of a replacement in the README (--replace BiasCurrent=...).
    FmuSource("ExampleController", "ambex_example_controller.py"),
)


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


def build_fmu(source: FmuSource, out_dir: Path, *, shim: bool = True) -> Path:
    """Build one FMU into `out_dir` and return its path."""
    from ..fmubuild.builder import build_fmu as build

    required = declared_requirements(FMU_REQUIRED)
    recommended = declared_requirements(FMU_RECOMMENDED)
    fmu = build(FMU_SRC / source.script, out_dir, packages=bundled_packages(),
                required=list(required.values()),
                recommended={recommended[name]: why for name, why in FMU_RECOMMENDED.items()}, shim=shim)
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


def source_digest() -> str:
    """A digest of everything that goes into the FMUs (bundled_sources) and of pythonfmu's version."""
    import hashlib

    import pythonfmu

    h = hashlib.sha256(pythonfmu.__version__.encode())
    h.update(repr(declared_requirements((*FMU_REQUIRED, *FMU_RECOMMENDED))).encode())
    for path in bundled_sources():
        h.update(str(path.relative_to(FMU_SRC)).encode())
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
        build_all(out_dir, quiet=quiet)
    return out_dir


def build_all(out_dir: Path | None = None, *, ssp: bool = True, quiet: bool = False) -> list[Path]:
    """Build every FMU and the systems `ambex.ssp` and `ambex-split.ssp` into `out_dir` (default_out_dir())."""
    out_dir = Path(out_dir) if out_dir is not None else default_out_dir()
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
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default: build/fmus of the source checkout, or of the current "
                             "directory when ambex is installed from a wheel)")
    parser.add_argument("--quiet", action="store_true", help="print nothing")


def run(args) -> int:
    build_all(args.out, quiet=args.quiet)
    return 0


def default_ssp_path(build_if_missing: bool = False, quiet: bool = True) -> Path:
    """ambex.ssp in default_out_dir(); with `build_if_missing`, (re)built first if absent or older than the sources."""
    out = default_out_dir()
    if build_if_missing:
        ensure_built(out, quiet=quiet)
    return out / "ambex.ssp"
