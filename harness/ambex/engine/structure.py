"""Plain description of a co-simulation system: components (FMUs), connections
between their variables, parameter values and the default experiment.

Nothing here knows about bearings or actuators; the bearing-specific default
system is built elsewhere from these classes.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterable, Union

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
class Connection:
    """Directed connection from an output ``src.src_var`` to an input ``dst.dst_var``."""

    src: str
    src_var: str
    dst: str
    dst_var: str

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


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
    def replace_component(self, name: str, fmu_path: Path | str) -> "SystemStructure":
        """Return a copy of this system where component ``name`` uses another FMU
        (same instance name, parameters and connections)."""
        self.component(name)  # raises KeyError if unknown
        comps = [replace(c, fmu_path=Path(fmu_path), parameters=dict(c.parameters))
                 if c.name == name else replace(c, parameters=dict(c.parameters))
                 for c in self.components]
        return replace(self, components=comps, connections=list(self.connections),
                       experiment=replace(self.experiment))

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


def connections_from_pairs(pairs: Iterable[tuple[str, str]]) -> list[Connection]:
    """Build connections from ``("A.y", "B.u")`` pairs (split at the first dot)."""
    out = []
    for a, b in pairs:
        src, src_var = a.split(".", 1)
        dst, dst_var = b.split(".", 1)
        out.append(Connection(src, src_var, dst, dst_var))
    return out
