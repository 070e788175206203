"""Build the ambex FMUs (and the default SSP system) from fmu_src/ with pythonfmu."""
from __future__ import annotations

import argparse
import re
from dataclasses import dataclass
from pathlib import Path

import ambex_fmukit
import ambex_model

FMU_SRC = Path(ambex_model.__file__).resolve().parents[1]
REPO_ROOT = FMU_SRC.parent
DEFAULT_OUT = REPO_ROOT / "build" / "fmus"
# The distributions an FMU needs at run time; their version specifiers come from pyproject.toml.
FMU_REQUIRED = ("numpy",)
FMU_RECOMMENDED = {"numba": "without it the model runs as plain Python, 7-130x slower"}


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
    """The packages every ambex FMU carries: the physics and the FMU kit."""
    return [Path(ambex_model.__file__).parent, Path(ambex_fmukit.__file__).parent]


STAMP = ".ambex-sources"


def source_digest() -> str:
    """A digest of everything that goes into the FMUs: fmu_src's sources, pythonfmu's version."""
    import hashlib

    import pythonfmu

    h = hashlib.sha256(pythonfmu.__version__.encode())
    h.update(repr(declared_requirements((*FMU_REQUIRED, *FMU_RECOMMENDED))).encode())
    tools = Path(__file__).resolve().parents[1] / "fmubuild"  # the builder and the shim
    for root in (FMU_SRC, tools):
        for path in sorted(root.rglob("*")):
            if path.suffix in (".py", ".c") and "__pycache__" not in path.parts:
                h.update(str(path.relative_to(root)).encode())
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
