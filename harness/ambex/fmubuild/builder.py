"""The one FMU builder: a pythonfmu script plus the packages it bundles, made safe to mix in one process.

Every FMU built by pythonfmu runs in the importer's one Python interpreter, with one `sys.modules`. Two
FMUs bundling a package of the same name share whichever copy was imported first, from the folder the
first FMU was unpacked into. So the builder

- renames each bundled package (or single module) to ``<name>_<tag>``, where the tag is a digest of all bundled sources, and
  rewrites the imports in the script and the packages to match: FMUs of one build share their modules
  (same code), FMUs of different builds never do;
- appends to each package's ``__init__`` an import of every module in it, so a package is complete in
  ``sys.modules`` once any FMU imported it, and an FMU of the same build still works after the first
  FMU's folder was deleted (an importer's temporary extraction);
- writes ``resources/requirements.txt`` (pythonfmu's convention, read by ``pythonfmu deploy``); a line
  ending in ``# recommended: <why>`` marks a package the FMU runs without;
- on Linux installs the status shim and drops pythonfmu's win64 library, which has none (see shim.py).
"""
from __future__ import annotations

import hashlib
import re
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Iterable, Sequence

from .shim import drop_unshimmed_binaries, install_shim_into_fmu

IGNORED = shutil.ignore_patterns("__pycache__", "*.pyc", "*.so", "*.o", "*.c")


def module_name(path: Path) -> str:
    """The import name of a package folder or of a single-module file."""
    path = Path(path)
    return path.stem if path.is_file() else path.name


def package_tag(packages: Iterable[Path]) -> str:
    """A digest of the names and sources of `packages` (folders or single .py files; 10 hex digits)."""
    h = hashlib.sha256()
    for pkg in sorted(map(Path, packages), key=module_name):
        h.update(module_name(pkg).encode() + b"\0")
        files = [pkg] if pkg.is_file() else sorted(p for p in pkg.rglob("*.py") if "__pycache__" not in p.parts)
        for path in files:
            h.update(str(path.relative_to(pkg.parent if pkg.is_file() else pkg)).encode() + b"\0"
                     + path.read_bytes() + b"\0")
    return h.hexdigest()[:10]


def renamer(names: dict[str, str]):
    """A function rewriting every whole-word occurrence of the keys of `names` in a source text."""
    if not names:
        return lambda text: text
    pattern = re.compile(r"\b(" + "|".join(map(re.escape, sorted(names, key=len, reverse=True))) + r")\b")
    return lambda text: pattern.sub(lambda m: names[m.group(1)], text)


def _bundle_package(src: Path, dest: Path, rename) -> None:
    shutil.copytree(src, dest, ignore=IGNORED)
    for path in dest.rglob("*.py"):
        path.write_text(rename(path.read_text()))
    modules = sorted(p.stem for p in dest.glob("*.py") if p.stem != "__init__")
    modules += sorted(p.name for p in dest.iterdir() if p.is_dir() and (p / "__init__.py").is_file())
    if modules:
        init = dest / "__init__.py"
        init.write_text(init.read_text() + (
            "\n\n# Added by the ambex FMU build: every module is imported while this FMU's folder exists, so\n"
            "# another FMU of the same build can use this package after the folder was deleted.\n"
            f"from . import {', '.join(modules)}  # noqa: E402,F401\n"))


def requirements_text(required: Sequence[str], recommended: dict[str, str] | None = None) -> str:
    """requirements.txt: `required` specifiers, then `recommended` ones with the reason in a comment."""
    lines = list(required)
    lines += [f"{spec}  # recommended: {why}" for spec, why in (recommended or {}).items()]
    return "\n".join(lines) + "\n"


def build_fmu(script: Path, out_dir: Path, *, packages: Sequence[Path] = (), required: Sequence[str] = (),
              recommended: dict[str, str] | None = None, shim: bool = True) -> Path:
    """Build the pythonfmu `script` with `packages` (package folders or single-module files) bundled,
    renamed as described above, into `out_dir`.

    `required`/`recommended` are pip requirement specifiers for resources/requirements.txt.
    Returns the path of the FMU (``<out_dir>/<model identifier>.fmu``).
    """
    from pythonfmu import FmuBuilder

    script = Path(script)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tag = package_tag(packages)
    rename = renamer({module_name(p): f"{module_name(p)}_{tag}" for p in packages})
    with tempfile.TemporaryDirectory(prefix="ambex_build_") as tmp:
        tmp = Path(tmp)
        files = []
        for pkg in map(Path, packages):
            if pkg.is_file():  # a single module
                dest = tmp / f"{pkg.stem}_{tag}.py"
                dest.write_text(rename(pkg.read_text()))
            else:
                dest = tmp / f"{pkg.name}_{tag}"
                _bundle_package(pkg, dest, rename)
            files.append(dest)
        if required or recommended:
            requirements = tmp / "requirements.txt"
            requirements.write_text(requirements_text(required, recommended))
            files.append(requirements)
        bundled_script = tmp / script.name  # beside the packages: pythonfmu imports it from its folder
        bundled_script.write_text(rename(script.read_text()))
        path_before = list(sys.path)
        try:
            fmu = Path(FmuBuilder.build_FMU(bundled_script, dest=out_dir, project_files=files))
        finally:
            sys.path[:] = path_before  # pythonfmu leaves the (deleted) build folders on sys.path
    if shim and sys.platform.startswith("linux"):
        install_shim_into_fmu(fmu)
        drop_unshimmed_binaries(fmu)
    return fmu
