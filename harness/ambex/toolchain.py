"""The one way ambex runs the system C compiler (status shim, native executor, test hosts).

`$CC` is honoured as a shell-style command (``CC="ccache gcc"`` works), else ``cc``, else ``gcc``.
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
from pathlib import Path
from typing import Iterable, Sequence


class CompileError(RuntimeError):
    """The compiler is missing or refused the source; the message carries the command and its output."""


def c_compiler() -> list[str]:
    """The compiler command as an argv prefix; CompileError if there is none."""
    cc = shlex.split(os.environ.get("CC", ""))
    if cc:
        return cc
    found = shutil.which("cc") or shutil.which("gcc")
    if found is None:
        raise CompileError("no C compiler found (cc/gcc not on PATH, CC unset)")
    return [found]


def has_c_compiler() -> bool:
    try:
        cmd = c_compiler()
    except CompileError:
        return False
    return shutil.which(cmd[0]) is not None or Path(cmd[0]).is_file()


def compile_c(sources: Sequence[Path], out: Path, *, shared: bool = True, include_dirs: Iterable[Path] = (),
              defines: dict[str, str | None] | None = None, flags: Sequence[str] = ("-O2",),
              link: Sequence[str] = ()) -> Path:
    """Compile `sources` into `out` (a shared library, or with ``shared=False`` an executable).

    `defines` maps a macro to its value (None: defined without one); `link` goes after the sources
    (libraries, linker options). Raises CompileError with the command and the compiler's output.
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [*c_compiler(), *flags]
    if shared:
        cmd += ["-shared", "-fPIC"]
    cmd += [f"-I{d}" for d in include_dirs]
    for name, value in (defines or {}).items():
        cmd.append(f"-D{name}" if value is None else f"-D{name}={value}")
    cmd += ["-o", str(out), *map(str, sources), *link]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as exc:
        raise CompileError(f"cannot run {cmd[0]!r}: {exc}") from exc
    if proc.returncode != 0 or not out.is_file():
        raise CompileError(f"compiling {', '.join(Path(s).name for s in sources)} failed (exit code "
                           f"{proc.returncode}).\ncommand: {shlex.join(cmd)}\nstdout:\n{proc.stdout}\n"
                           f"stderr:\n{proc.stderr}")
    return out


def c_string_literal(value: str) -> str:
    """`value` as a C string literal, for a -D define."""
    return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
