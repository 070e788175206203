"""Plain description of a co-simulation system: components (FMUs), connections
between their variables, parameter values and the default experiment.

Nothing here knows about bearings or actuators; the bearing-specific default
system is built elsewhere from these classes.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Container, Iterable, Union

ParameterValue = Union[float, int, bool, str]


@dataclass
class Component:
    """One FMU instance in the system.

    ``parameters`` maps FMU variable names to start values.  The Python type of
    each value carries the FMI type: ``bool`` -> Boolean, ``int`` -> Integer,
    ``float`` -> Real, ``str`` -> String.
    """

    name: str
    fmu_path: Path
    parameters: dict[str, ParameterValue] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.fmu_path = Path(self.fmu_path)
        self.parameters = dict(self.parameters)


@dataclass(frozen=True)
class LinearTransformation:
    """SSP 1.0's ssc:LinearTransformation of a connection: the input receives factor * output + offset.

    ambex uses it for outputs and inputs whose units differ by a scale only (mA into A: factor 1e-3).
    """

    factor: float = 1.0
    offset: float = 0.0

    def __str__(self) -> str:
        return f"x {self.factor!r}" + (f" + {self.offset!r}" if self.offset else "")


@dataclass(frozen=True)
class Connection:
    """Directed connection from an output ``src.src_var`` to an input ``dst.dst_var``.

    An ``optional`` connection offers a signal that a component may use or ignore: if either end's FMU
    has no such variable, the connection is dropped (and reported) instead of refused. The shipped
    systems offer the rotor's position and velocity to the controller slot this way.
    """

    src: str
    src_var: str
    dst: str
    dst_var: str
    optional: bool = False
    transformation: LinearTransformation | None = None

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"

    def renamed(self, component: str, mapping: dict[str, str]) -> "Connection":
        """This connection with the variables of `component` renamed by `mapping` (old name -> new name)."""
        src_var = mapping.get(self.src_var, self.src_var) if self.src == component else self.src_var
        dst_var = mapping.get(self.dst_var, self.dst_var) if self.dst == component else self.dst_var
        return replace(self, src_var=src_var, dst_var=dst_var)


@dataclass
class DefaultExperiment:
    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float | None = None


@dataclass
class SystemStructure:
    name: str
    components: list[Component]
    connections: list[Connection]
    experiment: DefaultExperiment = field(default_factory=DefaultExperiment)

    def __post_init__(self) -> None:
        self.components = list(self.components)
        self.connections = list(self.connections)

    # ------------------------------------------------------------------ access
    @property
    def component_names(self) -> list[str]:
        return [c.name for c in self.components]

    def component(self, name: str) -> Component:
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(f"no component named {name!r} in system {self.name!r} "
                       f"(components: {', '.join(self.component_names) or 'none'})")

    # ---------------------------------------------------------------- editing
    def replace_component(self, name: str, fmu_path: Path | str,
                          mapping: dict[str, str] | None = None) -> "SystemStructure":
        """Return a copy of this system where component ``name`` uses another FMU
        (same instance name, parameters and connections).

        ``mapping`` renames the component's variables where the new FMU calls them otherwise
        (``{"i1": "coil_top"}``: what the connections and parameter values named ``i1`` now go to
        ``coil_top``).
        """
        self.component(name)  # raises KeyError if unknown
        mapping = dict(mapping or {})
        comps = [replace(c, fmu_path=Path(fmu_path),
                         parameters={mapping.get(k, k): v for k, v in c.parameters.items()})
                 if c.name == name else replace(c, parameters=dict(c.parameters))
                 for c in self.components]
        return replace(self, components=comps, connections=[c.renamed(name, mapping) for c in self.connections],
                       experiment=replace(self.experiment))

    def variables_of(self, name: str) -> set[str]:
        """The variables of component ``name`` that the system's connections and parameter values use."""
        used = set(self.component(name).parameters)
        for c in self.connections:
            if c.src == name:
                used.add(c.src_var)
            if c.dst == name:
                used.add(c.dst_var)
        return used

    # ------------------------------------------------------------- validation
    def validate_names(self) -> None:
        """Check that component names are unique and every connection refers to
        known components; every input is driven at most once.

        Raises ValueError naming the offending component/connection.
        """
        seen: set[str] = set()
        for c in self.components:
            if not c.name:
                raise ValueError(f"system {self.name!r}: component with empty name")
            if c.name in seen:
                raise ValueError(f"system {self.name!r}: duplicate component name {c.name!r}")
            seen.add(c.name)
        driven: dict[tuple[str, str], Connection] = {}
        for con in self.connections:
            for role, comp in (("source", con.src), ("destination", con.dst)):
                if comp not in seen:
                    raise ValueError(
                        f"connection {con}: unknown {role} component {comp!r} "
                        f"(components: {', '.join(sorted(seen)) or 'none'})")
            key = (con.dst, con.dst_var)
            if key in driven:
                raise ValueError(f"connection {con}: input {con.dst}.{con.dst_var} is "
                                 f"already driven by {driven[key]}")
            driven[key] = con


def connections_from_pairs(pairs: Iterable[tuple[str, str]], optional: bool = False) -> list[Connection]:
    """Build connections from ``("A.y", "B.u")`` pairs (split at the first dot)."""
    out = []
    for a, b in pairs:
        src, src_var = a.split(".", 1)
        dst, dst_var = b.split(".", 1)
        out.append(Connection(src, src_var, dst, dst_var, optional=optional))
    return out


def drop_unmatched_optional(system: SystemStructure, variables: dict[str, Container[str]]
                            ) -> tuple[SystemStructure, list[Connection]]:
    """The system without its optional connections whose source or destination FMU lacks the variable,
    and those dropped connections. ``variables`` maps a component name to its FMU's variable names."""
    kept, dropped = [], []
    for con in system.connections:
        missing = con.src_var not in variables[con.src] or con.dst_var not in variables[con.dst]
        (dropped if con.optional and missing else kept).append(con)
    if not dropped:
        return system, []
    return replace(system, connections=kept), dropped
