"""The Python API for test engineers: load a system, set parameters, swap a component, run, get arrays.

    import ambex
    sim = ambex.load_system("build/fmus/ambex.ssp")
    sim.set("BiasCurrent.i_bias", 0.5)
    sim.set("bearing", 6205)                          # every component with a parameter `bearing`
    sim.replace("BiasCurrent", "my_controller.fmu")   # checked against the connections now
    sim.replace("BiasCurrent", "ctrl.fmu", {"i1": "coil_top", "dx": "x_meas"})   # its own names mapped in
    res = sim.run(stop_time=1.2, step_size=5e-5, algorithm="gauss-seidel")
    a = res["BearingPedestal.a_y_p"]                  # numpy array, one value per step
"""
from __future__ import annotations

import copy
import math
from dataclasses import replace
from pathlib import Path

from .fmi import INT32, ComponentError
from .interface import FmuInterface, IncompatibleComponent, check_fit, parse_bool, read_interface, unit_scale
from .run import run_system
from .observers import Results
from .structure import LinearTransformation, SystemStructure, drop_unmatched_optional


class Simulation:
    """A system ready to run; edits return nothing and change this object."""

    def __init__(self, system: SystemStructure):
        system.validate_names()
        # A copy: set() and replace() change this simulation only, not the structure it was made from.
        self.system = copy.deepcopy(system)
        self.replaced: set[str] = set()  # components swapped here: their open inputs are refused (check)
        self.notes: list[str] = []  # what the last replace() dropped or converted

    @property
    def components(self) -> list[str]:
        return [c.name for c in self.system.components]

    def describe(self, component: str) -> FmuInterface:
        """The component's FMU as read from its modelDescription (variables, units, ModelStructure)."""
        return _interface(component, self.system.component(component).fmu_path)

    def set(self, name: str, value) -> list[str]:
        """Set a parameter for the next runs; returns the components it went to.

        set("Component.variable", value) sets it on that component (a parameter or an input). A name without
        a component, set("variable", value), goes to every component whose FMU declares a parameter of that
        name: one setting that a system cut into several FMUs shares, such as the bearing preset `bearing`
        of Bearing.fmu and Pedestal.fmu. KeyError if none declares it.
        """
        comp, dot, var = name.partition(".")
        if not dot and name:
            targets = self.qualify(name)
            for qualified in targets:
                self.set(qualified, value)
            return [q.partition(".")[0] for q in targets]
        if not var:
            raise ValueError(f"{name!r}: expected Component.variable or a parameter's name")
        desc = self.describe(comp)
        v = desc.variables.get(var)
        if v is None:
            raise KeyError(f"{comp} ({desc.path.name}) has no variable {var!r}")
        if v.causality not in ("parameter", "input"):
            raise ValueError(f"{name}: causality is {v.causality!r}, only parameters and inputs can be set")
        typed = _typed(v.type, value, name)
        why = v.range_error(typed)
        if why:  # refused before anything runs, rather than by the FMU at t = 0 with the results folder made
            raise ValueError(f"{name}: {why}")
        self.system.component(comp).parameters[var] = typed
        return [comp]

    def qualify(self, name: str) -> list[str]:
        """The "Component.variable" names a set(name, ...) goes to: `name` itself if it names a component, else
        one per component whose FMU declares a parameter `name`; KeyError if none does."""
        if "." in name:
            return [name]
        targets = [c for c in self.components
                   if getattr(self.describe(c).variables.get(name), "causality", None) == "parameter"]
        if not targets:
            raise KeyError(f"no component has a parameter {name!r} (components: {', '.join(self.components)}); "
                           "give Component.variable")
        return [f"{c}.{name}" for c in targets]

    def replace(self, component: str, fmu_path: Path | str, mapping: dict[str, str] | None = None) -> list[str]:
        """Use another FMU for `component`, keeping its connections; refused (IncompatibleComponent) if the
        FMU lacks a connected variable or has it with another causality, type or unit.

        `mapping` renames what the system calls the component's variables to the new FMU's names
        ({"i1": "coil_top", "dx": "x_meas"}); unmapped names stay. Optional connections (the sensor signals
        a system offers) that the new FMU has no variable for are not wired. A unit that differs from the
        other end's by a scale only (mA for A) gets an SSP LinearTransformation on the connection. What was
        dropped or converted is listed in `notes`. An input of the new FMU that no connection drives must get
        a value (set) before the run (see `check`).

        The system's parameter values for the old FMU carry over where the new one has a settable variable
        of that name; the others are dropped and returned (they belonged to the old model).
        """
        mapping = dict(mapping or {})
        new = _interface(component, Path(fmu_path))
        used = self.system.variables_of(component)  # KeyError for an unknown component
        problems = []
        for old_name, new_name in mapping.items():
            if old_name not in used:
                problems.append(f"--map {old_name}={new_name}: the system connects or sets no variable {old_name!r} "
                                f"of {component} (it uses: {', '.join(sorted(used)) or 'none'})")
            elif new_name not in new.variables:
                problems.append(f"--map {old_name}={new_name}: {component} ({new.path.name}) has no variable "
                                f"{new_name!r}")
        if problems:
            raise IncompatibleComponent("; ".join(problems))
        candidate = self.system.replace_component(component, new.path, mapping)
        interfaces = {c.name: (new if c.name == component else _interface(c.name, c.fmu_path))
                      for c in candidate.components}
        params = candidate.component(component).parameters
        dropped = [p for p in params if p not in new.variables or not new.variables[p].settable]
        for p in dropped:
            del params[p]
        notes = []
        _, unwired = drop_unmatched_optional(candidate, {n: i.variables for n, i in interfaces.items()})
        notes += [f"{component}: {new.path.name} has no {c.dst_var if c.dst == component else c.src_var!r}: "
                  f"optional connection {c} not wired" for c in unwired]
        old_interfaces = {**interfaces, component: self.describe(component)}
        connections = []
        for before, con in zip(self.system.connections, candidate.connections):
            if component not in (con.src, con.dst):
                connections.append(con)
                continue
            # A unit conversion made for the old FMU's units goes with it (a gain of the user's own stays).
            t = con.transformation
            if t is not None and t.offset == 0.0 and t.factor == unit_scale(before, old_interfaces):
                con = replace(con, transformation=None)
            k = unit_scale(con, interfaces) if con not in unwired else None
            if k is not None and con.transformation is None:
                con = replace(con, transformation=LinearTransformation(k))
                notes.append(f"{con}: units {interfaces[con.src].variables[con.src_var].unit} -> "
                             f"{interfaces[con.dst].variables[con.dst_var].unit} converted by an SSP "
                             f"LinearTransformation, factor {k!r}")
            connections.append(con)
        candidate = replace(candidate, connections=connections)
        resolved, _ = drop_unmatched_optional(candidate, {n: i.variables for n, i in interfaces.items()})
        check_fit(resolved, interfaces, [component])
        self.system = candidate
        self.replaced.add(component)
        self.notes = notes
        return dropped

    def open_inputs(self, components=None) -> list[str]:
        """Inputs (Component.variable) of `components` (default: those replaced in this Simulation) that no
        connection drives and that have no value: they would stay at their start values unnoticed."""
        resolved, _ = drop_unmatched_optional(self.system, {c.name: self.describe(c.name).variables
                                                            for c in self.system.components})
        out = []
        for name in (self.replaced if components is None else components):
            driven = {c.dst_var for c in resolved.connections if c.dst == name}
            given = set(self.system.component(name).parameters)
            out += [f"{name}.{v}" for v in self.describe(name).names("input") if v not in driven and v not in given]
        return out

    def check(self) -> None:
        """Refuse (IncompatibleComponent) a replaced component's input that nothing drives and nothing sets."""
        open_ = self.open_inputs()
        if open_:
            raise IncompatibleComponent(
                "; ".join(f"{v}: input is driven by no connection and has no value (map a signal the system "
                          f"offers to it, --map SIGNAL={v.partition('.')[2]}, or give it one, --set {v}=VALUE)"
                          for v in open_))

    def save_ssp(self, path: Path | str) -> Path:
        """Write the system as it is now (swapped FMUs, mappings, unit conversions, values) as an SSP 1.0
        archive that ambex and other SSP tools open; returns the path."""
        from .ssp import write_ssp
        self.check()
        return write_ssp(self.system, Path(path))

    def run(self, *, stop_time: float | None = None, step_size: float | None = None, start_time: float | None = None,
            algorithm: str = "jacobi", record: list[str] | None = None, decimation: int = 1,
            out_dir: Path | str | None = None, run_name: str = "results", progress: bool = False,
            overrides: dict[str, dict] | None = None, keep_rows: bool = True) -> Results:
        """Run the system; see ambex.engine.run.run_system (`keep_rows=False`: rows on disk only). Refused before
        t = 0 if a replaced component has an open input (see `check`)."""
        self.check()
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
