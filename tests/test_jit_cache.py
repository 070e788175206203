"""The numba cache of the physics follows every function compiled into a kernel, not only the kernel's file."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import ambex_model

# One ball loaded straight down: the bearing force is the Hertz force of that ball, eq. (4)-(5).
PROBE = r"""
import numpy as np
from ambex_model import dynamics as dyn
from ambex_model.parameters import plant_from_named
plant = plant_from_named({"dent_length": 0.0, "shaft_speed": 0.0})
p, defects = dyn.pack_plant(plant)
balls = dyn.ball_offsets(plant.geometry.n_balls)
y = np.array([0.0, -5e-6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
out = np.zeros(dyn.O_SIZE)
dyn.advance(y, 0.0, 0, 1e-6, p, defects, balls, np.zeros(0), 0.0, 0.0, out)
print(repr(float(out[dyn.O_FBY])))
"""


def _force(pkg_root: Path, cache: Path) -> float:
    env = {"PYTHONPATH": str(pkg_root), "AMBEX_CACHE_DIR": str(cache), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, check=True)
    return float(proc.stdout.strip())


def test_editing_a_called_function_invalidates_the_compiled_kernel(tmp_path):
    root = tmp_path / "copy"
    pkg = root / "ambex_model"
    shutil.copytree(Path(ambex_model.__file__).parent, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "cache"
    before = _force(root, cache)
    assert before < 0  # the loaded ball pushes the pedestal down
    assert any(cache.rglob("*.nbi")), "the kernel was not cached"
    contact = pkg / "contact.py"
    text = contact.read_text()
    doubled = text.replace("return contact_stiffness * deformation_m * math.sqrt(deformation_m)",
                           "return 2.0 * contact_stiffness * deformation_m * math.sqrt(deformation_m)")
    assert doubled != text
    contact.write_text(doubled)
    after = _force(root, cache)
    # dynamics.advance is defined in dynamics.py, which did not change; hertz_force is compiled into it.
    assert after == 2.0 * before
