"""What an imported FMU offers, read from its modelDescription.xml without instantiating it, and whether a
system's connections and parameter values fit it.

This is the engine's one description of an FMU's variables: the FMI layer (fmi.FmuComponent), the SSP
reader and writer (ssp) and the Simulation API all use `FmuInterface`, and every connection or replacement
is judged by the one rule set in `check_fit`.

How it relates to the FMU kit: `ambex_fmukit.variables.VarSpec` is the *exporting* side, the declaration
an ambex FMU is built from (with ranges, checks and getters that stay inside the FMU). pythonfmu writes it
into modelDescription.xml; `Variable` is what an importer reads back from that file, for any FMU, ambex's
or not. tests/test_interface.py checks that the two agree for the shipped FMUs.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .units import BASE_UNIT_KEYS, same_dimension, scale_between

EXCHANGEABLE_TYPES = ("Real", "Integer", "Boolean")  # what connections route; String only as parameter
SETTABLE_CAUSALITIES = ("parameter", "input")


class IncompatibleComponent(ValueError):
    """A component does not fit the connections or parameters the system gives it."""


@dataclass(frozen=True)
class Variable:
    """One scalar variable of an imported FMU, as its modelDescription declares it."""

    name: str
    value_reference: int
    type: str  # Real | Integer | Boolean | String | Enumeration
    causality: str  # parameter | calculatedParameter | input | output | local | independent
    variability: str  # constant | fixed | tunable | discrete | continuous
    unit: str | None
    description: str | None
    min: float | None = None  # the declared range (the variable's or its declared type's), None if open
    max: float | None = None

    def range_error(self, value) -> str | None:
        """Why `value` lies outside the declared range, or None if it does not (or no range is declared)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return None
        lo, hi = self.min, self.max
        if (lo is None or value >= lo) and (hi is None or value <= hi):
            return None
        bounds = (f"[{lo:g}, {hi:g}]" if lo is not None and hi is not None
                  else f">= {lo:g}" if lo is not None else f"<= {hi:g}")
        return f"{value!r} is outside the range its modelDescription declares: {bounds}"

    @property
    def settable(self) -> bool:
        """Whether a system may give it a value (a parameter or input that is not a constant)."""
        return self.causality in SETTABLE_CAUSALITIES and self.variability != "constant"


@dataclass
class FmuInterface:
    """An FMU's variables, unit definitions and output dependencies (FMI 2.0 ModelStructure)."""

    path: Path
    model_name: str
    guid: str
    model_identifier: str
    variables: dict[str, Variable]
    # unit name -> base-unit exponents plus "factor"/"offset" where not 1/0 (only units with a BaseUnit)
    units: dict[str, dict[str, float]] = field(default_factory=dict)
    # output name -> the inputs it depends on directly; None: on all of them (FMI's default)
    dependencies: dict[str, set[str] | None] = field(default_factory=dict)
    generation_tool: str = ""
    version: str | None = None  # the model's version attribute, if it declares one

    def variable(self, name: str) -> Variable:
        try:
            return self.variables[name]
        except KeyError:
            raise KeyError(f"{self.path.name} has no variable {name!r}") from None

    def names(self, causality: str) -> list[str]:
        return [v.name for v in self.variables.values() if v.causality == causality]

    def inputs_affecting(self, output: str) -> set[str]:
        """Inputs that `output` depends on within the same communication point."""
        inputs = set(self.names("input"))
        deps = self.dependencies.get(output)
        return inputs if deps is None else deps & inputs

    @property
    def has_feedthrough(self) -> bool:
        """Whether any output depends directly on an input."""
        return any(self.inputs_affecting(o) for o in self.names("output"))

    @property
    def is_dynamic(self) -> bool:
        """Whether some output does not depend directly on any input (it comes from a state)."""
        return any(not self.inputs_affecting(o) for o in self.names("output"))


def read_interface(fmu_path: Path | str) -> FmuInterface:
    """Read an FMI 2.0 co-simulation FMU's interface; ValueError naming the file if it is not one."""
    from fmpy import read_model_description

    path = Path(fmu_path)
    if not path.is_file():
        raise ValueError(f"FMU file {path} does not exist")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:  # not a zip, no modelDescription.xml, bad XML
        raise ValueError(f"{path} is not a readable FMU: {exc}") from None
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise ValueError(f"{path.name} is not an FMI 2.0 co-simulation FMU")
    variables = {}
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        variables[v.name] = Variable(v.name, v.valueReference, v.type, v.causality or "local",
                                     v.variability or "continuous", unit or None, v.description,
                                     _bound(v, "min"), _bound(v, "max"))
    units: dict[str, dict[str, float]] = {}
    for u in md.unitDefinitions or []:
        if u.baseUnit is not None:
            b = u.baseUnit
            base = {k: getattr(b, k) for k in BASE_UNIT_KEYS if getattr(b, k)}
            if b.factor != 1.0:
                base["factor"] = b.factor
            if b.offset != 0.0:
                base["offset"] = b.offset
            units[u.name] = base
    dependencies: dict[str, set[str] | None] = {}
    for unknown in md.outputs:
        deps = unknown.dependencies
        dependencies[unknown.variable.name] = (None if deps is None
                                               else {d.name for d in deps if d.causality == "input"})
    return FmuInterface(path, md.modelName, md.guid, md.coSimulation.modelIdentifier, variables, units,
                        dependencies, md.generationTool or "", getattr(md, "version", None))


def _bound(v, which: str) -> float | None:
    """A variable's declared min or max as a number (fmpy keeps them as text), else its declared type's."""
    text = getattr(v, which, None)
    if text is None and v.declaredType is not None:
        text = getattr(v.declaredType, which, None)
    try:
        return None if text is None else float(text)
    except (TypeError, ValueError):
        return None


def check_fit(system, interfaces: dict[str, FmuInterface], names: list[str] | None = None) -> None:
    """Check that every connection and parameter value touching the components `names` (default: all) fits
    their FMUs: the variables exist, a connection goes from an output to an input of the same type
    (Integer and Enumeration count as one) and, for Reals, the same unit, or units of one dimension joined
    by the connection's LinearTransformation (a scale-only mismatch without one is refused with the factor
    to put on); a parameter value goes to a settable variable. Optional connections whose end an FMU lacks
    are the caller's to drop first (structure.drop_unmatched_optional).

    The one compatibility rule set of the engine: Execution (before a run), Simulation.replace (before a
    swap), ssp.read_system and ssp.build_ssd (reading and writing a system) all apply it.
    Raises IncompatibleComponent naming the component, the variable and what is wrong (all problems at once).
    """
    names = set(interfaces if names is None else names)
    problems: list[str] = []
    for con in system.connections:
        if con.src not in names and con.dst not in names:
            continue
        sv = interfaces[con.src].variables.get(con.src_var)
        dv = interfaces[con.dst].variables.get(con.dst_var)
        for comp, var, vname, role in ((con.src, sv, con.src_var, "output"), (con.dst, dv, con.dst_var, "input")):
            if comp not in names:
                continue
            if var is None:
                problems.append(f"{comp} ({interfaces[comp].path.name}): has no variable {vname!r}, which "
                                f"connection {con} needs as an {role}")
            elif var.causality != role:
                problems.append(f"{comp}.{vname}: causality is {var.causality!r}, connection {con} needs "
                                f"an {role}")
        if sv is None or dv is None:
            continue
        if _kind(sv.type) != _kind(dv.type):
            problems.append(f"{con}: type {sv.type} of {con.src}.{con.src_var} does not match type {dv.type} of "
                            f"{con.dst}.{con.dst_var}")
        elif _kind(sv.type) not in EXCHANGEABLE_TYPES:
            problems.append(f"{con}: variables of type {sv.type} cannot be exchanged")
        elif sv.type == "Real":
            problem = _unit_problem(con, sv, dv, interfaces[con.src], interfaces[con.dst])
            if problem:
                problems.append(problem)
        elif con.transformation is not None:
            problems.append(f"{con}: a LinearTransformation needs Real variables, not {sv.type}")
    for comp_def in system.components:
        if comp_def.name not in names:
            continue
        interface = interfaces[comp_def.name]
        for pname in comp_def.parameters:
            var = interface.variables.get(pname)
            if var is None:
                problems.append(f"{comp_def.name} ({interface.path.name}): has no variable {pname!r} to take the "
                                f"value the system sets")
            elif not var.settable:
                problems.append(f"{comp_def.name}.{pname}: causality {var.causality!r}, variability "
                                f"{var.variability!r}: its value cannot be set")
    if problems:
        raise IncompatibleComponent("; ".join(problems))


def unit_scale(con, interfaces: dict[str, FmuInterface]) -> float | None:
    """The factor k that converts `con`'s output into the unit of its input (value_in = k value_out), when the
    two units differ by a scale only (mA and A, mm and m, by their UnitDefinitions); None otherwise."""
    sv = interfaces[con.src].variables.get(con.src_var)
    dv = interfaces[con.dst].variables.get(con.dst_var)
    if sv is None or dv is None or sv.type != "Real" or not (sv.unit and dv.unit) or sv.unit == dv.unit:
        return None
    return scale_between(interfaces[con.src].units.get(sv.unit), interfaces[con.dst].units.get(dv.unit))


def _unit_problem(con, sv: Variable, dv: Variable, src: FmuInterface, dst: FmuInterface) -> str | None:
    """What is wrong with the units of a Real connection: none if equal (or a transformation converts between
    units of one dimension); a scale-only mismatch without a transformation is refused with the factor."""
    su, du = sv.unit or None, dv.unit or None
    if con.transformation is not None:
        if su == du or same_dimension(src.units.get(su), dst.units.get(du)):
            return None
        return (f"{con}: unit {su or 'none'!r} of {con.src}.{con.src_var} and unit {du or 'none'!r} of "
                f"{con.dst}.{con.dst_var} are of different dimensions; a LinearTransformation cannot join them")
    if su == du:
        return None
    k = scale_between(src.units.get(su), dst.units.get(du)) if su and du else None
    text = (f"{con}: unit {su or 'none'!r} of {con.src}.{con.src_var} does not match unit {du or 'none'!r} of "
            f"{con.dst}.{con.dst_var}")
    if k is not None:
        text += (f"; they differ by a scale only: put an SSP LinearTransformation factor = {k!r} on the "
                 "connection (Simulation.replace and ambex run --replace do so themselves)")
    return text


def _kind(fmi_type: str) -> str:
    return "Integer" if fmi_type == "Enumeration" else fmi_type


def parse_bool(value, where: str = "value") -> bool:
    """A Boolean from a bool, a number 0/1 or the words true/false (also yes/no, on/off, any case).

    The one reading of Booleans in the engine: SSP parameter values (`ssv:Boolean value="true"`), `ambex
    run --set X=true` and Python values given to Simulation.set.
    """
    if isinstance(value, bool):
        return value
    if isinstance(value, str):
        v = value.strip().lower()
        if v in ("1", "true", "yes", "on"):
            return True
        if v in ("0", "false", "no", "off"):
            return False
        raise ValueError(f"{where}: {value!r} is not a Boolean (use true/false)")
    if isinstance(value, (int, float)) and value in (0, 1):
        return bool(value)
    raise ValueError(f"{where}: {value!r} is not a Boolean (use true/false)")
