"""A normal install (a wheel, not `pip install -e`) builds the FMUs and reproduces the paper.

The wheel is built from a copy of the checkout and installed without dependencies into a fresh venv; the
dependencies come from this test's environment through a .pth file (installing numba, scipy, ... again
would take minutes and test pip, not ambex). The venv's own site-packages comes first on sys.path, so
ambex, ambex_model, ambex_fmukit and the wrapper scripts are the wheel's.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

import ambex
from ambex.bearing.build import FMUS, NATIVE_FMUS
from ambex.bearing.systems import default_system
from ambex.engine.run import run_system

CHECKOUT = Path(ambex.__file__).resolve().parents[2]
SKIP = shutil.ignore_patterns(".git", ".venv", "venv", "build", "out", "ambex-run", "__pycache__", "*.egg-info",
                              ".pytest_cache", "*.pyc", "dist")


def _run(cmd, cwd, env=None):
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(the fresh venv's bin folder, an environment without the checkout on any path)."""
    if not (CHECKOUT / "pyproject.toml").is_file():
        pytest.fail(f"{CHECKOUT} is not the source checkout this test builds a wheel from")
    root = tmp_path_factory.mktemp("install")
    src = root / "src"
    shutil.copytree(CHECKOUT, src, ignore=SKIP)
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(root / "dist"), str(src)], root)
    wheel = next((root / "dist").glob("ambex-*.whl"))
    names = set(subprocess.run([sys.executable, "-m", "zipfile", "-l", str(wheel)], capture_output=True,
                               text=True, check=True).stdout.split())
    for module in ("ambex_bearing_pedestal.py", "ambex_cache.py", "ambex/engine/native/executor.c",
                   "ambex/fmubuild/fmi2_status_shim.c"):
        assert module in names, f"the wheel lacks {module}"
    venv = root / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], root)
    py = venv / "bin" / "python"
    purelib = _run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], root).stdout.strip()
    Path(purelib, "_ambex_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run([str(py), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], root)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '/usr/bin:/bin')}"
    where = _run([str(py), "-c", "import ambex, ambex_model; print(ambex.__file__); print(ambex_model.__file__)"],
                 root, env).stdout.split()
    assert all(Path(p).is_relative_to(Path(purelib)) for p in where), where
    return venv / "bin", env


def test_an_installed_ambex_builds_the_fmus_and_reproduces_the_paper(installed, tmp_path, fmu_dir):
    bin_dir, env = installed
    work = tmp_path / "work"
    work.mkdir()
    # (no reference results: each is a run of an FMU, and this test is about the install)
    _run([str(bin_dir / "ambex"), "build", "--quiet", "--no-reference"], work, env)
    built = sorted(p.name for p in (work / "build" / "fmus").iterdir() if not p.name.startswith("."))
    # every FMU the build lists, from the wrapper scripts and packages the wheel installed
    assert built == sorted([f"{s.model_identifier}.fmu" for s in FMUS] + ["ambex-split.ssp", "ambex.ssp", "native"])
    assert {"BearingPedestal.fmu", "AmbActuator.fmu", "BiasCurrent.fmu", "Bearing.fmu", "Pedestal.fmu"} <= set(built)
    # the native build (issue 8) from the C sources the wheel installed as data files
    native = sorted(p.name for p in (work / "build" / "fmus" / "native").iterdir())
    assert native == sorted([f"{s.model_identifier}.fmu" for s in NATIVE_FMUS] + ["ambex-split.ssp", "ambex.ssp"])
    _run([str(bin_dir / "ambex"), "paper", "--quiet"], work, env)
    summary = json.loads((work / "out" / "paper" / "summary.json").read_text())
    assert summary["scenario"]["system"] == str(work / "build" / "fmus" / "ambex.ssp")
    # The installed FMUs are the checkout's physics: the paper run's first 0.05 s agree bit for bit with the
    # default system run here from the FMUs this test session built from the checkout.
    header = (work / "out" / "paper" / "with_amb.csv").open().readline().strip().split(",")
    rows = np.loadtxt(work / "out" / "paper" / "with_amb.csv", delimiter=",", skiprows=1, max_rows=1001)
    here = run_system(default_system(fmu_dir), stop_time=0.05, record=["BearingPedestal.a_y_p"])
    np.testing.assert_array_equal(rows[:, header.index("BearingPedestal.a_y_p")], here["BearingPedestal.a_y_p"])


def test_the_build_script_of_the_checkout_is_the_build_command():
    """build_fmu.py (named in the README) still points at the builder after the layout changed."""
    proc = _run([sys.executable, str(CHECKOUT / "build_fmu.py"), "--help"], CHECKOUT)
    assert "usage: ambex build" in proc.stdout and "--out" in proc.stdout
