"""The plain C FMI 2.0 host of tests/c_host/fmi2_host.c: build it, write its script, run it.

A process that is not Python: it loads the FMUs with dlopen, runs them with a Jacobi master, and can
free and dlclose them one by one while the others go on stepping.
"""
from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

from fmpy import extract, read_model_description

from ambex.fmubuild.shim import default_libpython, fmi2_headers
from ambex.toolchain import compile_c

SOURCE = Path(__file__).with_name("c_host") / "fmi2_host.c"


def build_host(out_dir: Path) -> Path:
    return compile_c([SOURCE], Path(out_dir) / "fmi2_host", shared=False, include_dirs=[fmi2_headers()],
                     link=["-ldl", "-lpthread", "-lm"])


@dataclass
class HostFmu:
    name: str
    unzip_dir: Path
    model_identifier: str
    guid: str
    vr: dict[str, int]


def unpack(name: str, fmu: Path, where: Path) -> HostFmu:
    md = read_model_description(str(fmu))
    folder = Path(where) / name
    extract(str(fmu), unzipdir=str(folder))
    return HostFmu(name, folder, md.coSimulation.modelIdentifier, md.guid,
                   {v.name: v.valueReference for v in md.modelVariables})


def script(fmus: list[HostFmu], *, starts: dict[str, dict[str, float]] = {}, connections=(), record=(),
           stop_time: float, step_size: float, threads: int = 0, unload=()) -> str:
    """The host's stdin: `connections` as ("A.y", "B.u") pairs, `record` as "A.y", `unload` as
    (name, steps to run on after it) in order; `threads` 0 steps in the main thread, n > 0 in n host
    threads one after the other."""
    by_name = {f.name: f for f in fmus}

    def ref(dotted: str) -> tuple[str, int]:
        fmu, var = dotted.split(".", 1)
        return fmu, by_name[fmu].vr[var]

    lines = [f"fmu {f.name} {f.unzip_dir} {f.model_identifier} {f.guid}" for f in fmus]
    lines += [f"real {fmu} {by_name[fmu].vr[var]} {value!r}" for fmu, values in starts.items()
              for var, value in values.items()]
    lines += ["conn %s %d %s %d" % (*ref(src), *ref(dst)) for src, dst in connections]
    lines += ["record %s %d" % ref(name) for name in record]
    lines.append(f"run {stop_time!r} {step_size!r} {int(threads)}")
    lines += [f"unload {name} {steps}" for name, steps in unload]
    lines.append("end")
    return "\n".join(lines) + "\n"


def python_env(**extra: str) -> dict[str, str]:
    """An environment in which a C host finds this interpreter's libpython and its packages."""
    env = {k: v for k, v in os.environ.items() if k not in ("AMBEX_LIBPYTHON", "PYTHONHOME", "PYTHONPATH")}
    env["AMBEX_LIBPYTHON"] = default_libpython() or ""
    env["PYTHONPATH"] = sysconfig.get_paths()["purelib"]
    env["PYTHONHOME"] = sys.base_prefix
    env.update(extra)
    return {k: v for k, v in env.items() if v is not None}


@dataclass
class HostRun:
    returncode: int
    stdout: str
    stderr: str

    def records(self) -> dict[tuple[str, int], tuple[float, int]]:
        """{(fmu, vr): (rms, distinct values)}."""
        out = {}
        for line in self.stdout.splitlines():
            if line.startswith("RECORD "):
                _, fmu, vr, _, rms, _, distinct, _, _ = line.split()
                out[(fmu, int(vr))] = (float(rms), int(distinct))
        return out

    def seconds_and_calls(self) -> tuple[float, int]:
        for line in self.stdout.splitlines():
            if line.startswith("STEPPED "):
                words = line.split()
                return float(words[6]), int(words[3])
        raise AssertionError("the host did not step:\n" + self.stdout + self.stderr)


def run_host(host: Path, text: str, env: dict[str, str], timeout: float = 120) -> HostRun:
    proc = subprocess.run([str(host)], input=text, capture_output=True, text=True, env=env, timeout=timeout)
    return HostRun(proc.returncode, proc.stdout, proc.stderr)
