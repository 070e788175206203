"""The Python API for test engineers: load a system, set parameters, swap a component, run, get arrays.

    import ambex
    sim = ambex.load_system("build/fmus/ambex.ssp")
    sim.set("BiasCurrent.i_bias", 0.5)
    sim.replace("BiasCurrent", "my_controller.fmu")   # checked against the connections now
    res = sim.run(stop_time=1.2, step_size=5e-5, algorithm="gauss-seidel")
    a = res["BearingPedestal.a_y_p"]                  # numpy array, one value per step
"""
from __future__ import annotations

import copy
import math
from pathlib import Path

from .fmi import INT32, ComponentError
from .interface import FmuInterface, check_fit, parse_bool, read_interface
from .run import run_system
from .observers import Results
from .structure import SystemStructure


class Simulation:
    """A system ready to run; edits return nothing and change this object."""

    def __init__(self, system: SystemStructure):
        system.validate_names()
        # A copy: set() and replace() change this simulation only, not the structure it was made from.
        self.system = copy.deepcopy(system)

    @property
    def components(self) -> list[str]:
        return [c.name for c in self.system.components]

    def describe(self, component: str) -> FmuInterface:
        """The component's FMU as read from its modelDescription (variables, units, ModelStructure)."""
        return _interface(component, self.system.component(component).fmu_path)

    def set(self, name: str, value) -> None:
        """Set a parameter for the next runs: set("Component.variable", value)."""
        comp, _, var = name.partition(".")
        if not var:
            raise ValueError(f"{name!r}: expected Component.variable")
        desc = self.describe(comp)
        v = desc.variables.get(var)
        if v is None:
            raise KeyError(f"{comp} ({desc.path.name}) has no variable {var!r}")
        if v.causality not in ("parameter", "input"):
            raise ValueError(f"{name}: causality is {v.causality!r}, only parameters and inputs can be set")
        self.system.component(comp).parameters[var] = _typed(v.type, value, name)

    def replace(self, component: str, fmu_path: Path | str) -> list[str]:
        """Use another FMU for `component`, keeping its connections; refused (IncompatibleComponent) if the
        FMU lacks a connected variable or has it with another causality, type or unit.

        The system's parameter values for the old FMU carry over where the new one has a settable variable
        of that name; the others are dropped and returned (they belonged to the old model).
        """
        candidate = self.system.replace_component(component, Path(fmu_path))
        interfaces = {c.name: _interface(c.name, c.fmu_path) for c in candidate.components}
        new = interfaces[component]
        params = candidate.component(component).parameters
        dropped = [p for p in params if p not in new.variables or not new.variables[p].settable]
        for p in dropped:
            del params[p]
        check_fit(candidate, interfaces, [component])
        self.system = candidate
        return dropped

    def run(self, *, stop_time: float | None = None, step_size: float | None = None, start_time: float | None = None,
            algorithm: str = "jacobi", record: list[str] | None = None, decimation: int = 1,
            out_dir: Path | str | None = None, run_name: str = "results", progress: bool = False,
            overrides: dict[str, dict] | None = None, keep_rows: bool = True) -> Results:
        """Run the system; see ambex.engine.run.run_system (`keep_rows=False`: rows on disk only)."""
        return run_system(self.system, stop_time=stop_time, step_size=step_size, start_time=start_time,
                          algorithm=algorithm, record=record, decimation=decimation,
                          out_dir=Path(out_dir) if out_dir is not None else None, run_name=run_name,
                          overrides=overrides, progress=progress, keep_rows=keep_rows)


def load_system(path: Path | str) -> Simulation:
    """Load an .ssp archive or an .ssd file (next to its FMUs)."""
    from .ssp import read_system
    return Simulation(read_system(Path(path)))


def _interface(name: str, fmu_path: Path) -> FmuInterface:
    try:
        return read_interface(fmu_path)
    except ValueError as exc:
        raise ComponentError(name, "load", None, None, [str(exc)]) from None


def _typed(fmi_type: str, value, name: str):
    try:
        if fmi_type == "Real":
            number = float(value)
            if not math.isfinite(number):  # also 1e400, which reads as inf
                raise ValueError(f"{name}: {value!r} is not a finite number")
            return number
        if fmi_type in ("Integer", "Enumeration"):
            if isinstance(value, str):
                value = value.strip()
                try:
                    number = int(value)
                except ValueError:
                    as_float = float(value)
                    if not as_float.is_integer():
                        raise ValueError from None
                    number = int(as_float)
            elif isinstance(value, float):
                if not value.is_integer():
                    raise ValueError
                number = int(value)
            else:
                number = int(value)
            if not INT32[0] <= number <= INT32[1]:
                # ctypes would pass 4294967299 as 3: refuse instead of running another model
                raise ValueError(f"{name}: {value!r} is outside the range of an FMI 2.0 Integer "
                                 f"({INT32[0]} to {INT32[1]})")
            return number
        if fmi_type == "Boolean":
            return parse_bool(value, name)
        return str(value)
    except ValueError as exc:
        if exc.args and str(exc.args[0]).startswith(f"{name}: "):
            raise
        raise ValueError(f"{name}: {value!r} is not a valid {fmi_type}") from None
    except (TypeError, OverflowError):
        raise ValueError(f"{name}: {value!r} is not a valid {fmi_type}") from None
