"""Build small test FMUs from a script text, with the same builder (kit, renaming, shim) as the shipped ones."""
from __future__ import annotations

import itertools
from pathlib import Path

_COUNTER = itertools.count(1)


def build_test_fmu(script: str, class_name: str, out_dir: Path) -> Path:
    """Build `script` (defining `class <class_name>(Fmi2Slave)`) into `out_dir/<class_name>.fmu`.

    The module gets a name unique in this process: pythonfmu FMUs share one interpreter and sys.modules.
    """
    from ambex.bearing.build import bundled_packages
    from ambex.fmubuild.builder import build_fmu

    src = Path(out_dir) / f"src_{class_name}_{next(_COUNTER)}"
    src.mkdir(parents=True)
    script_path = src / f"ambex_test_{class_name.lower()}_{next(_COUNTER)}.py"
    script_path.write_text(script)
    return build_fmu(script_path, out_dir, packages=bundled_packages())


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
