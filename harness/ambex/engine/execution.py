"""A loaded system: the structure's components as FMU instances, and the wiring between them.

It offers the primitives an algorithm composes (set a component's inputs from its sources, step it,
read its outputs) and the orders derived from the FMUs' ModelStructure. Knows nothing about bearings and
does not decide how time advances.

The protocol
------------
Algorithms (algorithms.py, coupled.py), the native tracer (native.py) and the observers (observers.py) use
an Execution through the members below and nothing else: no FmuComponent, no Buffer, no private attribute.
The native tracer offers exactly the same members (tests/test_protocol.py checks it), records the calls of
the second group and refuses anything else with UntracedCall. An algorithm marked `traceable` promises to
make the same calls at every communication step, with times that differ only by the step's start t.

Structure (no FMI call; identical on the tracer, which forwards them):
    names                   component names in system order
    step_order              Gauss-Seidel order (each component after those it reads; loops cut at a
                            component without direct feedthrough)
    evaluation              the refresh order, as Evaluation(name, set_inputs) entries (see `evaluation`)
    evaluation_order        the names of `evaluation`, for metadata
    late_inputs             components whose inputs `refresh` sets after all outputs are read
    connections             the system's connections
    sources(name)           components that drive an input of `name`
    has_feedthrough(name)   whether an output of `name` depends directly on one of its inputs
    is_dynamic(name)        whether `name` has an output that depends on no input directly (a state)
    feeds_directly(name, among)
                            whether an output of `name` routed into `among` depends directly on an input
                            coming from `among`
    routes_into(name, sources=None)
                            the Routes that set `name`'s inputs (from the given source components only),
                            opaque handles for `take` and `set_inputs_held`

Primitives (each a fixed sequence of FMI calls; the tracer records them in order):
    do_step(name, t, h)     fmi2DoStep
    set_inputs(name, t)     copy every route into `name` from its source's last read value, fmi2Set*
    read_outputs(name, t)   fmi2Get* of the routed and recorded outputs
    take(routes)            remember the routes' source values now (for a hold over a step)
    set_inputs_held(name, routes, start, mean, t)
                            set the inputs on `routes` to mean(start, now) or now, fmi2Set*
    refresh(t, read=True)   `evaluation` then `late_inputs`: every value brought to time t

Observers:
    recorded()              per component with recorded variables: a Record whose buffer holds those
                            variables first (the Recorder copies them, the native loop takes addresses)

The native loop, turning a trace into C ops (after tracing, never while):
    input_buffer(name), output_buffer(name)
                            the buffers set_inputs and read_outputs use (Buffer.native_block: count and
                            addresses for one fmi2SetReal/GetReal; Route.source_address/destination_address)
    buffers()               all of them (the native loop runs only if all are Real-only)
    component(name)         the FmuComponent: native_entry_points() for the ops, check() to report a failed
                            call; for everyone else, descriptions (units, GUID) and error reports only
"""
from __future__ import annotations

from dataclasses import dataclass

from .fmi import Buffer, FmuComponent
from .interface import IncompatibleComponent, check_fit
from .structure import Connection, SystemStructure

__all__ = ["Execution", "ExecutionProtocol", "Evaluation", "Record", "Route"]


@dataclass(frozen=True)
class Evaluation:
    """One entry of the refresh order: read `name`'s outputs, setting its inputs first if `set_inputs`.

    `set_inputs` is true for a direct-feedthrough component at its last listing: a component listed twice
    (a loop cut) is first only read, for the outputs that do not depend on its inputs; setting its inputs
    there would send values that the second listing replaces before anything depends on them.
    """

    name: str
    set_inputs: bool


@dataclass
class Route:
    """Copy one output slot into one input slot."""

    connection: Connection
    src_vals: object
    src_index: int
    dst_vals: object
    dst_index: int
    src_buffer: Buffer
    dst_buffer: Buffer

    def source_address(self) -> int:
        """Memory address of the source value (for the native loop)."""
        return self.src_buffer.address(self.connection.src_var)

    def destination_address(self) -> int:
        return self.dst_buffer.address(self.connection.dst_var)


@dataclass(frozen=True)
class Record:
    """A component's recorded variables: the first len(variables) values of `buffer` after every read."""

    component: str
    variables: list[str]
    units: list[str]
    buffer: Buffer


class ExecutionProtocol:
    """What Execution and the native tracer share: the names of the protocol (see the module docstring)
    and `refresh`, which is composed of primitives only, so that the tracer records exactly what it does."""

    STRUCTURE = ("names", "step_order", "evaluation", "evaluation_order", "late_inputs", "connections", "sources",
                 "has_feedthrough", "is_dynamic", "feeds_directly", "routes_into")
    PRIMITIVES = ("do_step", "set_inputs", "read_outputs", "take", "set_inputs_held", "refresh")

    def refresh(self, t: float, read: bool = True) -> None:
        """Bring every output and input to time t, once all components have reached t.

        Outputs first, in evaluation order, a direct-feedthrough component getting its inputs just
        before its outputs are read; then the inputs of the others, from outputs that are all of time
        t now (set earlier, a component would step with a value one step old). With `read` False the
        outputs of components without feedthrough are taken as already read.
        """
        for e in self.evaluation:
            if e.set_inputs:
                self.set_inputs(e.name, t)
                self.read_outputs(e.name, t)
            elif read or self.has_feedthrough(e.name):
                self.read_outputs(e.name, t)
        for n in self.late_inputs:
            self.set_inputs(n, t)


class Execution(ExecutionProtocol):
    """The FMU instances of a system, wired, between instantiation and termination."""

    def __init__(self, system: SystemStructure, record: dict[str, list[str]] | None = None):
        system.validate_names()
        self.system = system
        self.components: dict[str, FmuComponent] = {}
        for comp_def in system.components:
            self.components[comp_def.name] = FmuComponent(comp_def.name, comp_def.fmu_path)
        check_fit(system, {n: c.interface for n, c in self.components.items()})
        self.names = [c.name for c in system.components]
        self.connections = list(system.connections)
        self.record = {n: list((record or {}).get(n, [])) for n in self.names}
        self._sources = {n: frozenset(c.src for c in system.connections if c.dst == n) for n in self.names}
        self._feedthrough = {n: self.components[n].interface.has_feedthrough for n in self.names}
        self.evaluation = self._evaluation()
        self.step_order = self._step_order()
        # Inputs set again after all outputs are read: those of components without feedthrough, and of those
        # whose inputs were set before one of their sources was read (a loop cut, see _evaluation).
        last = {e.name: i for i, e in enumerate(self.evaluation)}
        self.late_inputs = [n for n in self.names if not self._feedthrough[n]
                            or any(last[s] > last[n] for s in self._sources[n])]
        self.routes: dict[str, list[Route]] = {}

    # ------------------------------------------------------------------ structure queries
    @property
    def evaluation_order(self) -> list[str]:
        return [e.name for e in self.evaluation]

    def sources(self, name: str) -> frozenset[str]:
        return self._sources[name]

    def has_feedthrough(self, name: str) -> bool:
        return self._feedthrough[name]

    def is_dynamic(self, name: str) -> bool:
        return self.components[name].interface.is_dynamic

    def feeds_directly(self, name: str, among: set[str]) -> bool:
        """Whether an output of `name` routed to a component in `among` depends directly on an input from `among`."""
        interface = self.components[name].interface
        inputs_from = {c.dst_var for c in self.connections if c.dst == name and c.src in among}
        return any(interface.inputs_affecting(c.src_var) & inputs_from for c in self.connections
                   if c.src == name and c.dst in among and c.dst != name)

    def routes_into(self, name: str, sources: set[str] | None = None) -> list[Route]:
        """The routes that set `name`'s inputs, in connection order; only those from `sources` if given."""
        if name not in self.routes:
            raise RuntimeError(f"{name}: routes exist once the Execution is initialized")
        return [r for r in self.routes[name] if sources is None or r.connection.src in sources]

    def component(self, name: str) -> FmuComponent:
        return self.components[name]

    # ------------------------------------------------------------------ orders
    def _direct_edges(self) -> dict[str, set[str]]:
        """dst -> sources whose output reaches an output of dst within the same instant."""
        edges: dict[str, set[str]] = {n: set() for n in self.names}
        for con in self.connections:
            interface = self.components[con.dst].interface
            if any(con.dst_var in interface.inputs_affecting(o) for o in interface.names("output")):
                edges[con.dst].add(con.src)
        return edges

    def _evaluation(self) -> list[Evaluation]:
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
                cut = [n for n in pending if not self.feeds_directly(n, set(pending))]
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
        order += again
        return [Evaluation(n, self._feedthrough[n] and n not in order[i + 1:]) for i, n in enumerate(order)]

    def _step_order(self) -> list[str]:
        """Gauss-Seidel order: each component after the components it reads, cycles cut at one without feedthrough."""
        deps = {n: {c.src for c in self.connections if c.dst == n and c.src != n} for n in self.names}
        order, done, pending = [], set(), list(self.names)
        while pending:
            ready = [n for n in pending if deps[n] <= done]
            if not ready:
                # A loop: step first a component whose outputs do not depend on its inputs at the same instant.
                no_ft = [n for n in pending if not self._feedthrough[n]]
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
        for con in self.connections:
            if con.src_var not in routed_out[con.src]:
                routed_out[con.src].append(con.src_var)
            routed_in[con.dst].append(con.dst_var)
        self._outputs: dict[str, Buffer | None] = {}
        self._inputs: dict[str, Buffer | None] = {}
        for n in self.names:
            comp = self.components[n]
            rec = self.record[n]
            # Recorded variables first, so that one slice of the buffer is the component's record.
            reads = rec + [v for v in routed_out[n] if v not in rec]
            self._outputs[n] = comp.reader(reads) if reads else None
            self._inputs[n] = comp.reader(routed_in[n]) if routed_in[n] else None
        self.routes = {n: [] for n in self.names}
        for con in self.connections:
            src, dst = self._outputs[con.src], self._inputs[con.dst]
            src_vals, si = src.slot(con.src_var)
            dst_vals, di = dst.slot(con.dst_var)
            self.routes[con.dst].append(Route(con, src_vals, si, dst_vals, di, src, dst))

    def recorded(self) -> list[Record]:
        """The recorded variables of each component that records any, in system order (after initialize)."""
        out = []
        for n in self.names:
            if self.record[n]:
                comp = self.components[n]
                out.append(Record(n, list(self.record[n]), [comp.variable(v).unit or "" for v in self.record[n]],
                                  self._outputs[n]))
        return out

    def input_buffer(self, name: str) -> Buffer | None:
        """The buffer `set_inputs(name)` writes (None if nothing is routed into `name`); for the native loop."""
        return self._inputs[name]

    def output_buffer(self, name: str) -> Buffer | None:
        """The buffer `read_outputs(name)` fills (None if nothing of `name` is routed or recorded)."""
        return self._outputs[name]

    def buffers(self) -> list[Buffer]:
        return [b for b in (*self._outputs.values(), *self._inputs.values()) if b is not None]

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

    # ------------------------------------------------------------------ primitives
    def do_step(self, name: str, t: float, h: float) -> None:
        self.components[name].do_step(t, h)

    def set_inputs(self, name: str, t: float) -> None:
        routes = self.routes[name]
        if routes:
            for r in routes:
                r.dst_vals[r.dst_index] = r.src_vals[r.src_index]
            self._inputs[name].write(t)

    def take(self, routes: list[Route]) -> list[float]:
        """The current values of the routes' sources (to hold them over a step, see set_inputs_held)."""
        return [r.src_vals[r.src_index] for r in routes]

    def set_inputs_held(self, name: str, routes: list[Route], start: list[float], mean: bool, t: float) -> None:
        """Set `name`'s inputs on `routes` to the mean of `start` (from `take`) and the sources' values now
        (a trapezoidal hold over the step just taken by the sources), or to the values now; then write."""
        for k, r in enumerate(routes):
            end = r.src_vals[r.src_index]
            r.dst_vals[r.dst_index] = 0.5 * (start[k] + end) if mean else end
        self._inputs[name].write(t)

    def read_outputs(self, name: str, t: float) -> None:
        buf = self._outputs[name]
        if buf is not None:
            buf.read(t)

    def terminate(self) -> None:
        for comp in self.components.values():
            comp.terminate_and_free()
