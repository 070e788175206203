"""A loaded system: the structure's components as FMU instances, and the wiring between them.

It offers the primitives an algorithm composes (set a component's inputs from its sources, step it,
read its outputs) and the two orders derived from the FMUs' ModelStructure. Knows nothing about
bearings and does not decide how time advances.
"""
from __future__ import annotations

from dataclasses import dataclass

from .fmi import Buffer, FmuComponent
from .structure import SystemStructure


class IncompatibleComponent(ValueError):
    """A component does not fit the connections or parameters the system gives it."""


def check_fit(system: SystemStructure, components: dict[str, FmuComponent], names: list[str] | None = None) -> None:
    """Check that every connection and parameter touching `names` exists with the right causality, type and unit.

    Raises IncompatibleComponent with a message naming the component, the variable and what is wrong.
    """
    names = set(names or components)
    problems: list[str] = []
    for con in system.connections:
        if con.src not in names and con.dst not in names:
            continue
        src, dst = components[con.src], components[con.dst]
        sv, dv = src.variables.get(con.src_var), dst.variables.get(con.dst_var)
        for comp, var, name, role in ((src, sv, con.src_var, "output"), (dst, dv, con.dst_var, "input")):
            if comp.name not in names:
                continue
            if var is None:
                problems.append(f"{comp.name} ({comp.fmu_path.name}): has no variable {name!r}, which connection "
                                f"{con} needs as an {role}")
            elif var.causality != role:
                problems.append(f"{comp.name}.{name}: causality is {var.causality!r}, connection {con} needs "
                                f"an {role}")
        if sv is None or dv is None:
            continue
        if sv.type != dv.type:
            problems.append(f"{con}: type {sv.type} of {con.src}.{con.src_var} does not match type {dv.type} of "
                            f"{con.dst}.{con.dst_var}")
        elif sv.type == "Real" and sv.unit != dv.unit:
            problems.append(f"{con}: unit {sv.unit or 'none'!r} of {con.src}.{con.src_var} does not match unit "
                            f"{dv.unit or 'none'!r} of {con.dst}.{con.dst_var}")
    for comp_def in system.components:
        if comp_def.name not in names:
            continue
        comp = components[comp_def.name]
        for pname in comp_def.parameters:
            var = comp.variables.get(pname)
            if var is None:
                problems.append(f"{comp.name} ({comp.fmu_path.name}): has no variable {pname!r} to take the "
                                f"value the system sets")
            elif var.causality not in ("parameter", "input"):
                problems.append(f"{comp.name}.{pname}: causality is {var.causality!r}, so its value cannot be set")
    if problems:
        raise IncompatibleComponent("; ".join(problems))


@dataclass
class Route:
    """Copy one output slot into one input slot."""

    src_vals: object
    src_index: int
    dst_vals: object
    dst_index: int


class Execution:
    """The FMU instances of a system, wired, between instantiation and termination."""

    def __init__(self, system: SystemStructure, record: dict[str, list[str]] | None = None):
        system.validate_names()
        self.system = system
        self.components: dict[str, FmuComponent] = {}
        for comp_def in system.components:
            self.components[comp_def.name] = FmuComponent(comp_def.name, comp_def.fmu_path)
        check_fit(system, self.components)
        self.names = [c.name for c in system.components]
        self.record = {n: list((record or {}).get(n, [])) for n in self.names}
        self.evaluation_order = self._evaluation_order()
        self.step_order = self._step_order()
        self.sources = {n: {c.src for c in system.connections if c.dst == n} for n in self.names}
        self.feedthrough = {n: self.components[n].has_feedthrough for n in self.names}
        # Inputs set again after all outputs are read: those of components without feedthrough, and of those
        # whose inputs were set before one of their sources was read (a loop cut, see _evaluation_order).
        last = {n: i for i, n in enumerate(self.evaluation_order)}
        self._late_inputs = [n for n in self.names if not self.feedthrough[n]
                             or any(last[s] > last[n] for s in self.sources[n])]

    # ------------------------------------------------------------------ orders
    def _direct_edges(self) -> dict[str, set[str]]:
        """dst -> sources whose output reaches an output of dst within the same instant."""
        edges: dict[str, set[str]] = {n: set() for n in self.names}
        for con in self.system.connections:
            dst = self.components[con.dst]
            if any(con.dst_var in dst.inputs_affecting(o) for o in dst._feedthrough):
                edges[con.dst].add(con.src)
        return edges

    def _evaluation_order(self) -> list[str]:
        """Order in which outputs are refreshed at a communication point: sources before direct-feedthrough users.

        A component may appear twice: first for outputs that do not depend on its inputs, then again after
        its sources (see the loop case below).
        """
        edges = self._direct_edges()
        order, done, again = [], set(), []
        pending = list(self.names)
        while pending:
            ready = [n for n in pending if edges[n] <= done | {n}]
            if not ready:
                # A loop between components is not an algebraic loop if one of them feeds the others only
                # outputs that do not depend on its inputs from them (a pedestal's motion, say, while its
                # acceleration depends on the bearing force): read it first, and once more at the end.
                cut = [n for n in pending if not self._feeds_directly(n, set(pending))]
                if not cut:
                    loop = ", ".join(pending)
                    raise IncompatibleComponent(
                        f"algebraic loop: the outputs of {loop} depend on each other's inputs directly "
                        "(ModelStructure); a fixed-step master cannot order them")
                ready = cut[:1]
                again.append(cut[0])
            for n in ready:
                order.append(n)
                done.add(n)
                pending.remove(n)
        return order + again

    def _feeds_directly(self, name: str, among: set[str]) -> bool:
        """Whether an output of `name` routed to a component in `among` depends directly on an input from `among`."""
        comp = self.components[name]
        inputs_from = {c.dst_var for c in self.system.connections if c.dst == name and c.src in among}
        return any(comp.inputs_affecting(c.src_var) & inputs_from for c in self.system.connections
                   if c.src == name and c.dst in among and c.dst != name)

    def _step_order(self) -> list[str]:
        """Gauss-Seidel order: each component after the components it reads, cycles cut at one without feedthrough."""
        deps = {n: {c.src for c in self.system.connections if c.dst == n and c.src != n} for n in self.names}
        order, done, pending = [], set(), list(self.names)
        while pending:
            ready = [n for n in pending if deps[n] <= done]
            if not ready:
                # A loop: step first a component whose outputs do not depend on its inputs at the same instant.
                no_ft = [n for n in pending if not self.components[n].has_feedthrough]
                ready = [(no_ft or pending)[0]]
            for n in ready:
                order.append(n)
                done.add(n)
                pending.remove(n)
        return order

    # ------------------------------------------------------------------ wiring
    def _wire(self) -> None:
        routed_out: dict[str, list[str]] = {n: [] for n in self.names}
        routed_in: dict[str, list[str]] = {n: [] for n in self.names}
        for con in self.system.connections:
            if con.src_var not in routed_out[con.src]:
                routed_out[con.src].append(con.src_var)
            routed_in[con.dst].append(con.dst_var)
        self.outputs: dict[str, Buffer] = {}
        self.inputs: dict[str, Buffer | None] = {}
        self.n_recorded: dict[str, int] = {}
        for n in self.names:
            comp = self.components[n]
            rec = self.record[n]
            # Recorded variables first, so that one slice of the buffer is the component's record.
            reads = rec + [v for v in routed_out[n] if v not in rec]
            self.outputs[n] = comp.reader(reads) if reads else None
            self.inputs[n] = comp.reader(routed_in[n]) if routed_in[n] else None
            self.n_recorded[n] = len(rec)
        self.routes: dict[str, list[Route]] = {n: [] for n in self.names}
        for con in self.system.connections:
            src_vals, si = self.outputs[con.src].slot(con.src_var)
            dst_vals, di = self.inputs[con.dst].slot(con.dst_var)
            self.routes[con.dst].append(Route(src_vals, si, dst_vals, di))

    # ------------------------------------------------------------------ lifecycle
    def initialize(self, start_time: float, stop_time: float | None, overrides: dict[str, dict] | None = None) -> None:
        overrides = overrides or {}
        for comp_def in self.system.components:
            comp = self.components[comp_def.name]
            comp.instantiate()
            comp.call("setupExperiment", start_time, None, start_time, stop_time)
            values = {**comp_def.parameters, **overrides.get(comp_def.name, {})}
            comp.call("enterInitializationMode", start_time)
            comp.set_start_values(values)
        self._wire()
        # Spread initial values, so that direct-feedthrough outputs see their inputs.
        self.refresh(start_time)
        for n in self.names:
            self.components[n].call("exitInitializationMode", start_time)
        self.refresh(start_time)

    def set_inputs(self, name: str, t: float) -> None:
        routes = self.routes[name]
        if routes:
            for r in routes:
                r.dst_vals[r.dst_index] = r.src_vals[r.src_index]
            self.inputs[name].write(t)

    def take(self, routes: list[Route]) -> list[float]:
        """The current values of the routes' sources (to hold them over a step, see set_inputs_held)."""
        return [r.src_vals[r.src_index] for r in routes]

    def set_inputs_held(self, name: str, routes: list[Route], start: list[float], mean: bool, t: float) -> None:
        """Set `name`'s inputs on `routes` to the mean of `start` (from `take`) and the sources' values now
        (a trapezoidal hold over the step just taken by the sources), or to the values now; then write."""
        for k, r in enumerate(routes):
            end = r.src_vals[r.src_index]
            r.dst_vals[r.dst_index] = 0.5 * (start[k] + end) if mean else end
        self.inputs[name].write(t)

    def read_outputs(self, name: str, t: float) -> None:
        buf = self.outputs[name]
        if buf is not None:
            buf.read(t)

    def refresh(self, t: float, read: bool = True) -> None:
        """Bring every output and input to time t, once all components have reached t.

        Outputs first, in evaluation order, a direct-feedthrough component getting its inputs just
        before its outputs are read; then the inputs of the others, from outputs that are all of time
        t now (set earlier, a component would step with a value one step old). With `read` False the
        outputs of components without feedthrough are taken as already read.
        """
        for n in self.evaluation_order:
            if self.feedthrough[n]:
                self.set_inputs(n, t)
                self.read_outputs(n, t)
            elif read:
                self.read_outputs(n, t)
        for n in self._late_inputs:
            self.set_inputs(n, t)

    def terminate(self) -> None:
        for comp in self.components.values():
            comp.terminate_and_free()
