"""Build small test FMUs from a script text, with the same builder (kit, renaming, shim) as the shipped ones."""
from __future__ import annotations

import itertools
from pathlib import Path

_COUNTER = itertools.count(1)


def build_test_fmu(script: str, class_name: str, out_dir: Path, packages=None) -> Path:
    """Build `script` (defining `class <class_name>(Fmi2Slave)`) into `out_dir/<class_name>.fmu`, bundling
    `packages` (default: those of the shipped FMUs).

    The module gets a name unique in this process: pythonfmu FMUs share one interpreter and sys.modules.
    """
    from ambex.bearing.build import bundled_packages
    from ambex.fmubuild.builder import build_fmu

    src = Path(out_dir) / f"src_{class_name}_{next(_COUNTER)}"
    src.mkdir(parents=True)
    script_path = src / f"ambex_test_{class_name.lower()}_{next(_COUNTER)}.py"
    script_path.write_text(script)
    return build_fmu(script_path, out_dir, packages=bundled_packages() if packages is None else packages)


CONSTANT_CURRENT = '''
from ambex_fmukit import Fmi2Slave


class {name}(Fmi2Slave):
    model_description = "Test controller: constant coil currents"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("level", {current!r}, "Current of both coils", "A", tunable=True)
        self.parameter("fail_at", 1e9, "Time from which the FMU reports an error", "s")
        self.output("i1", "Coil current 1", "{unit}", getter=lambda: self.level)
        self.output("i2", "Coil current 2", "{unit}", getter=lambda: self.level)

    def step(self, t, h):
        if t >= self.fail_at - 1e-12:  # the step that starts at fail_at fails
            self.fail("test failure requested by fail_at = %r s" % self.fail_at)
'''


# Reports the Python thread state its calls run in (ctypes.pythonapi: the process's libpython, in any host).
THREAD_STATE_PROBE = '''
import ctypes

from ambex_fmukit import Fmi2Slave

_api = ctypes.pythonapi
_api.PyThreadState_Get.restype = ctypes.c_void_p
_api.PyThreadState_GetID.restype = ctypes.c_uint64
_api.PyThreadState_GetID.argtypes = [ctypes.c_void_p]
for _name in ("PyInterpreterState_Get", "PyInterpreterState_ThreadHead", "PyThreadState_Next"):
    getattr(_api, _name).restype = ctypes.c_void_p
_api.PyInterpreterState_ThreadHead.argtypes = _api.PyThreadState_Next.argtypes = [ctypes.c_void_p]


def _thread_states_alive():
    n, ts = 0, _api.PyInterpreterState_ThreadHead(_api.PyInterpreterState_Get())
    while ts:
        n, ts = n + 1, _api.PyThreadState_Next(ts)
    return n


class ThreadStateProbe(Fmi2Slave):
    model_description = "Test FMU: reports the Python thread state its calls run in"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.output("thread_state_id", "PyThreadState_GetID of the state running this call", "1",
                    getter=lambda: float(_api.PyThreadState_GetID(_api.PyThreadState_Get())))
        self.output("thread_states_alive", "Number of thread states of the interpreter", "1",
                    getter=lambda: float(_thread_states_alive()))

    def step(self, t, h):
        pass
'''
