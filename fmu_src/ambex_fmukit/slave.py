"""A pythonfmu slave base class that makes an FMU as well-formed as the Modelica Reference FMUs.

What it adds to pythonfmu 0.7.0:
- a modelDescription with UnitDefinitions, a unit and description on every Real, min/max, and a
  ModelStructure whose Outputs list their true direct-feedthrough dependencies and whose InitialUnknowns
  list every output and calculated parameter with the inputs and parameters it depends on;
- checked sets: a value outside its range is refused with a message naming the variable and the range;
- the convention that makes an error an fmi2Error rather than pythonfmu's fmi2Fatal: the message is
  logged with status Error before raising (see fmi2_status_shim.c, which maps it);
- full FMU state save/restore and serialization of every registered variable and of the internal
  attributes a model lists in `internal_state`, bit for bit; a state to restore is checked completely
  (format, model, keys, types, shapes, ranges, with the checks of a set) before any of it is applied;
- the FMI 2.0 co-simulation state machine: a call out of order (exitInitializationMode without
  enterInitializationMode, doStep after fmi2Terminate, ...) is refused with fmi2Error;
- no non-finite Real with fmi2OK: fmi2GetReal of a value that is not finite is fmi2Error naming it.
"""
from __future__ import annotations

import copy
import datetime
import json
import math
import sys
import traceback
from pathlib import Path
from typing import Any, Iterable

import numpy as np
from pythonfmu import Fmi2Slave as _PythonFmuSlave
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real
from xml.etree.ElementTree import Element, SubElement

from ._version import __version__
from .requirements import description_line, missing_recommended, read_requirements
from .units import UNITS
from .variables import VarSpec

STATE_FORMAT = "ambex-fmu-state/1"
INT32 = (-2**31, 2**31 - 1)  # an FMI 2.0 Integer is a C int

# The FMI 2.0 co-simulation modes and the calls each allows (besides get/set and FMU states).
INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED = "instantiated", "initialization mode", "stepping", "terminated"


class ModelError(ValueError):
    """Bad input or a model that cannot go on; reported to the importer as fmi2Error."""


class AmbexSlave(_PythonFmuSlave):
    """Base of every ambex FMU; subclasses declare variables with `declare` and implement `step`."""

    model_description: str = ""
    default_stop_time: float = 1.2
    default_step_size: float = 5e-5
    internal_state: tuple[str, ...] = ()

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu 0.7.0 also puts the resources folder in front of sys.path at every fmi2Instantiate.
        if len(sys.path) > 1 and sys.path[0] in sys.path[1:]:
            del sys.path[0]
        self.author = "ambex developers"
        self.license = "MIT"
        self.version = __version__
        requirements = read_requirements(Path(self.resources) / "requirements.txt") if self.resources else []
        self.description = " ".join(filter(None, (self.model_description, description_line(requirements))))
        self.specs: dict[str, VarSpec] = {}
        self._spec_by_vr: dict[int, VarSpec] = {}
        self._real_getters: dict[int, Any] = {}
        self._plain_inputs: dict[int, str] = {}  # Real inputs whose only check is "finite"
        self._computed: set[str] = set()  # variables read through a getter, not an attribute
        self._previewing = False
        self._input_hook = self._find_input_hook()
        self.time = 0.0
        self.initialized = False
        for text in missing_recommended(requirements):
            self.log(f"{self.instance_name}: {text}", Fmi2Status.warning, "logStatusWarning")
        self.mode = INSTANTIATED

    # ------------------------------------------------------------------ declarations
    def declare(self, name: str, type: str, causality: str, description: str, *, unit: str | None = None,
                variability: str | None = None, start: Any = None, initial: str | None = None,
                min: float | None = None, max: float | None = None, depends_on: Iterable[str] = (),
                check=None, getter=None, display_unit: str | None = None) -> VarSpec:
        if type == "Real" and unit is None:
            raise TypeError(f"{name}: every Real needs a unit")
        if unit is not None and unit not in UNITS:
            raise TypeError(f"{name}: unit {unit!r} is not in ambex_fmukit.units.UNITS")
        if variability is None:
            variability = {"parameter": "fixed", "calculatedParameter": "fixed"}.get(
                causality, "continuous" if type == "Real" else "discrete")
        if initial is None and causality in ("parameter", "input"):
            initial = None  # FMI's default (exact) applies
        spec = VarSpec(name, type, causality, variability, description, unit=unit, display_unit=display_unit,
                       start=start, initial=initial, min=min, max=max, depends_on=tuple(depends_on), check=check)
        cls = {"Real": Real, "Integer": Integer, "Boolean": Boolean}[type]
        if start is not None and getter is None:
            setattr(self, name, start)
        if getter is not None:
            self._computed.add(name)
        var = cls(name, causality=Fmi2Causality[causality], variability=Fmi2Variability[variability],
                  description=description, getter=getter,
                  initial=Fmi2Initial[initial] if initial else None)
        self.register_variable(var, nested=False)
        spec.value_reference = var.value_reference
        self.specs[name] = spec
        self._spec_by_vr[var.value_reference] = spec
        if type == "Real":
            self._real_getters[var.value_reference] = var.getter
            if causality == "input" and min is None and max is None and check is None:
                self._plain_inputs[var.value_reference] = name
        return spec

    def parameter(self, name, start, description, unit=None, *, type="Real", tunable=False, positive=False, **kw):
        """A parameter; `positive` refuses values <= 0 (a bound FMI's inclusive min cannot say); `check`, a
        function raising ValueError with the message, refuses others (before min and max are checked)."""
        if positive:
            kw["check"] = greater_than(name, 0.0, unit or "")
        return self.declare(name, type, "parameter", description, unit=unit, start=start,
                            variability="tunable" if tunable else "fixed", **kw)

    def parameters_from(self, infos, defaults: dict, names=None) -> None:
        """Declare the parameters described by `infos` (objects with name, description, unit, display_unit,
        type, positive, min and optionally max), those in `names` only if given, with start values from `defaults`."""
        for info in infos:
            if names is None or info.name in names:
                self.parameter(info.name, defaults[info.name], info.description, info.unit, type=info.type,
                               display_unit=info.display_unit, positive=info.positive, min=info.min,
                               max=getattr(info, "max", None), check=getattr(info, "check", None))

    def calculated(self, name, description, unit, getter, **kw):
        return self.declare(name, "Real", "calculatedParameter", description, unit=unit, getter=getter,
                            initial="calculated", **kw)

    def input(self, name, start, description, unit, **kw):
        return self.declare(name, "Real", "input", description, unit=unit, start=start, **kw)

    def output(self, name, description, unit, *, type="Real", depends_on=(), getter=None, **kw):
        if getter is None and not hasattr(self, name):
            setattr(self, name, 0.0 if type == "Real" else (0 if type == "Integer" else False))
        return self.declare(name, type, "output", description, unit=unit, depends_on=depends_on, getter=getter,
                            initial="calculated", **kw)

    # ------------------------------------------------------------------ errors
    def fail(self, message: str) -> None:
        """Log `message` as an error of this instance and raise; the importer sees fmi2Error."""
        if not self._previewing:
            self.log(f"{self.instance_name}: {message}", Fmi2Status.error)
        raise ModelError(message)

    def _preview(self) -> None:
        """Bring the outputs in line with the start values set so far, during initialization mode.

        Importers (libcosim among them) read outputs there to spread initial values. A value that does not
        fit (yet: a user may set R before r) is not an error now; it is reported when initialization ends.
        """
        self._previewing = True
        try:
            self.initialize()
        except Exception:
            pass
        finally:
            self._previewing = False

    def _guarded(self, what: str, func, *args, fallback=None):
        """Run an FMI entry point so that no exception reaches pythonfmu.

        pythonfmu 0.7.0 turns a Python exception into fmi2Fatal and, after the second one in an instance,
        crashes the host (use after free in its error path). So errors are logged, never raised: a logged
        Error becomes fmi2Error and a logged Fatal fmi2Fatal in the status shim. `fallback` is returned
        instead of the result.
        """
        try:
            return func(*args)
        except ModelError:
            return fallback  # already logged by fail()
        except ValueError as exc:  # a ParameterError from the physics: the input was wrong
            self.log(f"{self.instance_name}: {what}: {exc}", Fmi2Status.error)
        except Exception as exc:  # a bug: say so loudly, with the traceback, as fatal
            self.log(f"{self.instance_name}: internal error in {what}: {exc!r}\n{traceback.format_exc()}",
                     Fmi2Status.fatal)
        return fallback

    # ------------------------------------------------------------------ FMI entry points
    def _require_mode(self, function: str, *allowed: str) -> None:
        if self.mode not in allowed:
            self.fail(f"{function} is not allowed in {self.mode} (only in {' or '.join(allowed)}; "
                      "the FMI 2.0 order is setupExperiment, enterInitializationMode, exitInitializationMode, "
                      "doStep..., terminate)")

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        def setup():
            self._require_mode("fmi2SetupExperiment", INSTANTIATED)
            if not math.isfinite(start_time):
                self.fail(f"start time = {start_time!r} s is outside its allowed range: a finite number")
            if stop_time is not None and not (math.isfinite(stop_time) and stop_time >= start_time):
                self.fail(f"stop time = {stop_time!r} s is outside its allowed range: finite and >= the start "
                          f"time {start_time!r} s")
            self.time = float(start_time)
        self._guarded("fmi2SetupExperiment", setup)

    def enter_initialization_mode(self):
        def enter():
            self._require_mode("fmi2EnterInitializationMode", INSTANTIATED)
            self.mode = INITIALIZATION
            self._preview()
        self._guarded("fmi2EnterInitializationMode", enter)

    def exit_initialization_mode(self):
        def finish():
            self._require_mode("fmi2ExitInitializationMode", INITIALIZATION)
            self.initialize()
            self.initialized = True
            self.mode = STEPPING
        self._guarded("exitInitializationMode", finish)

    def terminate(self):
        # Also from initialization mode: an importer ends an instance whose initialization failed that way.
        def end():
            self._require_mode("fmi2Terminate", INITIALIZATION, STEPPING)
            self.mode = TERMINATED
        self._guarded("fmi2Terminate", end)

    def initialize(self) -> None:
        """Check the parameters together and compute what follows from them (override)."""

    def do_step(self, current_time: float, step_size: float) -> bool:
        # False (fmi2Discard, or fmi2Error with the logged message) keeps a failed step visible even to
        # an importer that bypasses the status shim.
        return self._guarded("doStep", self._do_step, current_time, step_size, fallback=False)

    def _do_step(self, current_time: float, step_size: float) -> bool:
        if self.mode != STEPPING:
            if self.mode == INITIALIZATION:
                self.fail("doStep before initialization ended successfully (see the earlier error)")
            self._require_mode("fmi2DoStep", STEPPING)
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.fail(f"communication step size = {step_size!r} s is outside its allowed range: > 0 s")
        if not math.isfinite(current_time):
            self.fail(f"communication point = {current_time!r} s is outside its allowed range: a finite number")
        if abs(current_time - self.time) > 1e-9 * max(1.0, abs(self.time)):
            self.fail(f"doStep at t = {current_time!r} s, but the FMU is at t = {self.time!r} s "
                      "(restore a saved FMU state to go back in time)")
        self.step(self.time, step_size)
        self.time = current_time + step_size
        return True

    def step(self, t: float, h: float) -> None:
        raise NotImplementedError

    def get_real(self, vrs):
        getters = self._real_getters
        try:
            values = [float(getters[vr]()) for vr in vrs]
        except Exception:
            values = None
        else:
            total = sum(values)
            if total - total == 0.0:  # all finite: the hot path
                return values
        return self._guarded("fmi2GetReal", self._get_real_checked, vrs, fallback=[math.nan] * len(vrs))

    def _get_real_checked(self, vrs):
        """fmi2GetReal one value at a time, naming the variable that has no finite value."""
        out = []
        for vr in vrs:
            spec = self._spec_by_vr.get(vr)
            if spec is None or spec.type != "Real":
                self.fail(f"fmi2GetReal: no Real variable has valueReference {vr}")
            try:
                value = float(self._real_getters[vr]())
            except (ArithmeticError, ValueError) as exc:  # e.g. OverflowError from parameters like d_b = 1e300
                self.fail(f"fmi2GetReal: {spec.name} cannot be computed from the values set: "
                          f"{type(exc).__name__}: {exc}")
            if not math.isfinite(value):
                self.fail(f"fmi2GetReal: {spec.name} = {value!r} {spec.unit or ''} is not a finite number; "
                          "the parameters or inputs it follows from admit no value".replace("  ", " "))
            out.append(value)
        return out

    def _set(self, vrs, values, kind: str):
        if self.mode == TERMINATED:
            self.fail(f"fmi2Set{kind} is not allowed after fmi2Terminate")
        plain = self._plain_inputs if kind == "Real" else {}
        names = []
        for vr, value in zip(vrs, values):
            name = plain.get(vr)
            if name is not None and value - value == 0.0:  # an unchecked input, finite: the hot path
                names.append(name)
                continue
            spec = self._spec_by_vr.get(vr)
            if spec is None or spec.type != kind:
                self.fail(f"fmi2Set{kind}: no {kind} variable has valueReference {vr}")
            self._check_settable(spec)
            self._check_value(spec, value)
            names.append(spec.name)
        previous = {name: getattr(self, name) for name in names}
        for name, value in zip(names, values):
            setattr(self, name, value)
        react = self._input_hook if (self.initialized and self._input_hook is not None) else self.on_set
        try:
            react(names)
        except Exception:
            # A refused value is not kept: the FMU stays as it was before the call.
            for name, value in previous.items():
                setattr(self, name, value)
            react(names)
            raise
        if not self.initialized:
            self._preview()

    def _check_settable(self, spec: VarSpec) -> None:
        if spec.causality not in ("parameter", "input"):
            article = "an" if spec.causality[0] in "aeiou" else "a"
            self.fail(f"{spec.name} is {article} {spec.causality} and cannot be set")
        if spec.variability == "fixed" and self.initialized:
            self.fail(f"{spec.name} is a fixed parameter and can only be set before initialization ends")

    def _check_value(self, spec: VarSpec, value) -> None:
        problem = value_problem(spec, value)
        if problem:
            self.fail(problem)

    def on_set(self, names: list[str]) -> None:
        """Called after values were set (override to recompute direct-feedthrough outputs once initialized;
        during initialization mode the base class calls `initialize` itself, see `_preview`)."""

    def set_real(self, vrs, values):
        # Hot path of every communication step: unchecked Real inputs after initialization, all finite
        # (a NaN or an infinity makes the sum NaN or infinite; such calls take the checked path below).
        if self.mode is STEPPING:
            plain = self._plain_inputs
            try:
                names = [plain[vr] for vr in vrs]
            except KeyError:
                names = None
            total = sum(values)
            if names is not None and total - total == 0.0:
                attrs = self.__dict__
                hook = self._input_hook
                if hook is None:
                    attrs.update(zip(names, values))
                    return
                previous = [attrs[n] for n in names]
                attrs.update(zip(names, values))
                try:
                    hook(names)
                except Exception as exc:
                    # Refused (already logged if it was a ModelError): keep the values from before the call.
                    attrs.update(zip(names, previous))
                    self._guarded("fmi2SetReal", hook, names)
                    if not isinstance(exc, ModelError):
                        self._guarded("fmi2SetReal", _reraise, exc)
                return
        self._guarded("fmi2SetReal", self._set, vrs, [float(v) for v in values], "Real")

    #: Called with no arguments (if not None) after inputs were set once initialization has ended, to
    #: recompute what depends on them at once (direct feedthrough). Raising refuses the values. Without
    #: it, an overridden `on_set` is called instead.
    on_inputs_set = None

    def _find_input_hook(self):
        if self.on_inputs_set is not None:
            return lambda names: self.on_inputs_set()
        if type(self).on_set is not AmbexSlave.on_set:
            return self.on_set
        return None

    def set_integer(self, vrs, values):
        self._guarded("fmi2SetInteger", self._set, vrs, [int(v) for v in values], "Integer")

    def set_boolean(self, vrs, values):
        self._guarded("fmi2SetBoolean", self._set, vrs, [bool(v) for v in values], "Boolean")

    def set_string(self, vrs, values):
        self._guarded("fmi2SetString", self.fail, "this FMU has no String variables")

    def _get_typed(self, vrs, kind: str, convert, fallback):
        def read():
            out = []
            for vr in vrs:
                spec = self._spec_by_vr.get(vr)
                if spec is None or spec.type != kind:
                    self.fail(f"fmi2Get{kind}: no {kind} variable has valueReference {vr}")
                out.append(convert(getattr(self, spec.name) if spec.name not in self._computed else
                                   self.vars[vr].getter()))
            return out
        return self._guarded(f"fmi2Get{kind}", read, fallback=[fallback] * len(vrs))

    def get_integer(self, vrs):
        return self._get_typed(vrs, "Integer", int, 0)

    def get_boolean(self, vrs):
        return self._get_typed(vrs, "Boolean", bool, False)

    def get_string(self, vrs):
        return self._guarded("fmi2GetString", self.fail, "this FMU has no String variables", fallback=[""] * len(vrs))

    # ------------------------------------------------------------------ FMU state
    def _state_names(self) -> list[str]:
        names = [s.name for s in self.specs.values() if s.causality in ("parameter", "input")
                 or (s.causality == "output" and hasattr(self, s.name))]
        # Not the mode (initialization or stepping): restoring a state does not undo exitInitializationMode.
        return names + ["time", *self.internal_state]

    def _get_fmu_state(self):
        return self._guarded("fmi2GetFMUstate", lambda: {
            "format": STATE_FORMAT, "model": self.modelName,
            "values": {n: copy.deepcopy(getattr(self, n)) for n in self._state_names()}})

    def _set_fmu_state(self, state):
        def restore():
            values = self._checked_state(state)
            previous = {name: getattr(self, name) for name in values}
            for name, value in values.items():
                setattr(self, name, copy.deepcopy(value))
            try:
                self.on_state_restored()  # the model's checks of the values together
            except Exception as exc:
                for name, value in previous.items():
                    setattr(self, name, value)
                self.on_state_restored()
                if isinstance(exc, ModelError):
                    raise
                self.fail(f"fmi2SetFMUstate: refused, nothing restored: {exc}")
        self._guarded("fmi2SetFMUstate", restore)

    def _checked_state(self, state) -> dict:
        """The values of `state` once every one has passed the checks of a set; fail() names the first that
        does not (the FMU is not touched: a state is applied whole or not at all)."""
        def refuse(why: str):
            self.fail(f"fmi2SetFMUstate: refused, nothing restored: {why}")
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
            reason = state.get("reason", "") if isinstance(state, dict) else ""
            refuse(f"not an ambex FMU state {reason}".strip())
        if set(state) != {"format", "model", "values"}:
            refuse(f"unexpected keys {sorted(map(str, set(state) - {'format', 'model', 'values'}))}")
        if state["model"] != self.modelName:
            refuse(f"the state belongs to {state['model']!r}, not {self.modelName!r}")
        values = state["values"]
        if not isinstance(values, dict):
            refuse("no values")
        names = self._state_names()
        missing = [n for n in names if n not in values]
        unknown = [str(n) for n in values if n not in names]
        if missing or unknown:
            refuse(f"it does not hold this FMU's variables (missing: {', '.join(missing) or 'none'}; "
                   f"unknown: {', '.join(unknown[:5]) or 'none'})")
        for name in names:
            value = values[name]
            spec = self.specs.get(name)
            if spec is not None:
                problem = _type_problem(spec.name, spec.type, value)
                if problem is None and spec.causality in ("parameter", "input"):
                    problem = value_problem(spec, value)
                elif problem is None and spec.type == "Real" and not math.isfinite(value):
                    problem = f"{name} = {value!r} is not a finite number"
            elif name == "time":
                problem = _type_problem(name, "Real", value)
                if problem is None and not math.isfinite(value):
                    problem = f"time = {value!r} s is not a finite number"
            else:
                problem = _like_problem(name, getattr(self, name), value)
            if problem:
                refuse(problem)
        return {name: values[name] for name in names}

    def on_state_restored(self) -> None:
        """Rebuild caches derived from restored attributes (override)."""

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        def encode(v):
            if isinstance(v, np.ndarray):
                return {"__ndarray__": v.tolist(), "dtype": str(v.dtype), "shape": list(v.shape)}
            raise TypeError(f"cannot serialize {type(v).__name__}")
        # json writes floats with repr, which reads back to the identical double.
        return json.dumps(state, default=encode, allow_nan=True).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        def decode(d):
            if "__ndarray__" in d:
                return np.array(d["__ndarray__"], dtype=d["dtype"]).reshape(d["shape"])
            return d
        try:
            return json.loads(bytes(data).decode("utf-8"), object_hook=decode)
        except Exception as exc:  # refused by fmi2SetFMUstate with this reason, not raised here
            return {"format": "unreadable", "reason": repr(exc)}

    # ------------------------------------------------------------------ modelDescription
    def to_xml(self, model_options: dict[str, str] = dict()) -> Element:
        root = super().to_xml(model_options)
        # pythonfmu's variables and structure are replaced by complete ones; its header is kept.
        for tag in ("ModelVariables", "ModelStructure", "DefaultExperiment", "UnitDefinitions"):
            node = root.find(tag)
            if node is not None:
                root.remove(node)
        root.set("generationDateAndTime", datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"))
        root.set("numberOfEventIndicators", "0")
        cosim = root.find("CoSimulation")
        cosim.set("canGetAndSetFMUstate", "true")
        cosim.set("canSerializeFMUstate", "true")
        cosim.set("canHandleVariableCommunicationStepSize", "true")
        cosim.set("needsExecutionTool", "true")  # a Python with the packages of resources/requirements.txt
        children = list(root)
        insert_at = 1 + children.index(cosim)
        used = sorted({s.unit for s in self.specs.values() if s.unit})
        if used:
            unit_defs = Element("UnitDefinitions")
            for name in used:
                exponents, factor, displays = UNITS[name]
                unit = SubElement(unit_defs, "Unit", name=name)
                base = {k: str(v) for k, v in exponents.items()}
                if factor != 1.0:
                    base["factor"] = repr(factor)
                # An empty BaseUnit would claim "dimensionless"; a unit FMI cannot express gets none.
                if base or name == "1":
                    SubElement(unit, "BaseUnit", base)
                for dname, dfactor in displays.items():
                    SubElement(unit, "DisplayUnit", name=dname, factor=repr(dfactor))
            root.insert(insert_at, unit_defs)
            insert_at += 1
        # LogCategories come before DefaultExperiment in the schema.
        log_node = root.find("LogCategories")
        if log_node is not None:
            insert_at = list(root).index(log_node) + 1
        SubElement_at(root, insert_at, "DefaultExperiment", startTime="0.0",
                      stopTime=repr(self.default_stop_time), stepSize=repr(self.default_step_size))
        variables = SubElement(root, "ModelVariables")
        ordered = sorted(self.specs.values(), key=lambda s: s.value_reference)
        index = {s.name: i + 1 for i, s in enumerate(ordered)}
        for spec in ordered:
            attrs = {"name": spec.name, "valueReference": str(spec.value_reference),
                     "description": spec.description, "causality": spec.causality,
                     "variability": spec.variability}
            if spec.initial:
                attrs["initial"] = spec.initial
            sv = SubElement(variables, "ScalarVariable", attrs)
            type_attrs: dict[str, str] = {}
            if spec.unit:
                type_attrs["unit"] = spec.unit
                if spec.display_unit:
                    type_attrs["displayUnit"] = spec.display_unit
            if spec.min is not None:
                type_attrs["min"] = _fmt(spec.min, spec.type)
            if spec.max is not None:
                type_attrs["max"] = _fmt(spec.max, spec.type)
            if spec.causality in ("parameter", "input") or spec.initial in ("exact", "approx"):
                type_attrs["start"] = _fmt(getattr(self, spec.name), spec.type)
            SubElement(sv, spec.type, type_attrs)
        structure = SubElement(root, "ModelStructure")
        outputs = [s for s in ordered if s.causality == "output"]
        if outputs:
            node = SubElement(structure, "Outputs")
            for s in outputs:
                deps = " ".join(str(index[d]) for d in sorted(s.depends_on, key=index.__getitem__))
                attrs = {"index": str(index[s.name]), "dependencies": deps}
                if deps:
                    attrs["dependenciesKind"] = " ".join("dependent" for _ in s.depends_on)
                SubElement(node, "Unknown", attrs)
        initial = [s for s in ordered if s.causality in ("output", "calculatedParameter")
                   and s.initial in ("approx", "calculated")]
        if initial:
            node = SubElement(structure, "InitialUnknowns")
            # FMI 2.0 reads a missing `dependencies` as "all knowns", inputs included, which makes an importer
            # see algebraic loops through every connection (OMSimulator does). In initialization mode an
            # output depends on the inputs it feeds through (`depends_on`, the same law as when stepping) and
            # possibly on any parameter (listed all: a superset, never a missing dependency); a calculated
            # parameter on parameters only.
            parameters = [index[p.name] for p in ordered if p.causality == "parameter"]
            for s in initial:
                inputs = [index[d] for d in s.depends_on] if s.causality == "output" else []
                deps = " ".join(str(i) for i in sorted(set(parameters + inputs)))
                SubElement(node, "Unknown", {"index": str(index[s.name]), "dependencies": deps})
        return root


def _reraise(exc: Exception):
    raise exc


def value_problem(spec: VarSpec, value) -> str | None:
    """Why `value` cannot be given to `spec` (a parameter or input), or None: the checks of every set."""
    unit = f" {spec.unit}" if spec.unit else ""
    if spec.type == "Boolean":
        return None
    if spec.type == "Real" and not math.isfinite(value):
        return f"{spec.name} = {value!r}{unit} is outside its allowed range: a finite number"
    if spec.type == "Integer" and not INT32[0] <= value <= INT32[1]:
        return f"{spec.name} = {value!r} is outside its allowed range: a 32-bit integer"
    if spec.check is not None:  # first: it names the allowed values better than a range can
        try:
            spec.check(value)
        except ValueError as exc:
            return str(exc)
    if spec.min is not None and value < spec.min:
        return f"{spec.name} = {value!r}{unit} is outside its allowed range: >= {spec.min!r}{unit}"
    if spec.max is not None and value > spec.max:
        return f"{spec.name} = {value!r}{unit} is outside its allowed range: <= {spec.max!r}{unit}"
    return None


def _type_problem(name: str, fmi_type: str, value) -> str | None:
    # An int stands for a Real only where it converts exactly (a JSON state writes 2.0 as 2.0, so this is rare).
    ok = {"Real": lambda v: isinstance(v, float) or (isinstance(v, int) and not isinstance(v, bool)
                                                     and abs(v) <= 2**53),
          "Integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
          "Boolean": lambda v: isinstance(v, bool)}[fmi_type](value)
    return None if ok else f"{name} = {value!r:.60} is not a {fmi_type}"


def _like_problem(name: str, current, value) -> str | None:
    """Why `value` cannot replace the internal attribute `current` (same kind, dtype and shape, finite)."""
    if isinstance(current, np.ndarray):
        if not isinstance(value, np.ndarray) or value.dtype != current.dtype or value.shape != current.shape:
            got = (f"dtype {value.dtype}, shape {value.shape}" if isinstance(value, np.ndarray)
                   else type(value).__name__)
            return f"{name} must be an array of dtype {current.dtype} and shape {current.shape}, not {got}"
        if value.dtype.kind == "f" and not np.isfinite(value).all():
            return f"{name} holds values that are not finite"
        return None
    if type(value) is not type(current) and not (isinstance(current, float) and _type_problem(name, "Real", value)
                                                 is None):
        return f"{name} = {value!r:.60} is not a {type(current).__name__}"
    if isinstance(value, float) and not math.isfinite(value):
        return f"{name} = {value!r} is not a finite number"
    return None


def greater_than(name: str, bound: float, unit: str):
    """A check refusing values <= bound, with the message every ambex FMU uses."""
    def check(value):
        if not value > bound:
            raise ValueError(f"{name} = {value!r} {unit} is outside its allowed range: > {bound!r} {unit}".replace(
                "  ", " "))
    return check


def SubElement_at(parent: Element, position: int, tag: str, **attrs) -> Element:
    node = Element(tag, attrs)
    parent.insert(position, node)
    return node


def _fmt(value, type_: str) -> str:
    if type_ == "Real":
        return repr(float(value))
    if type_ == "Integer":
        return str(int(value))
    return "true" if value else "false"


# pythonfmu's C++ loader looks for `class X(Fmi2Slave):` in the script; model scripts import this name.
Fmi2Slave = AmbexSlave
