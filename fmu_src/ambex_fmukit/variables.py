"""Declarations of an FMU's variables with everything the modelDescription needs to be honest."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Optional


@dataclass
class VarSpec:
    """One FMI 2.0 scalar variable as ambex declares it (the exporting side).

    pythonfmu writes it into modelDescription.xml; an importer reads it back as
    `ambex.engine.interface.Variable` (name, type, causality, variability, unit; `depends_on` as the
    ModelStructure dependencies), which knows nothing of `check`, `start` or ranges: those stay inside the FMU.

    `depends_on` names, for an output, the inputs it depends on within the same communication point
    (direct feedthrough); an empty tuple means none.
    `check` raises a ParameterError for a value outside the physical range; it runs on every set.
    """

    name: str
    type: str  # "Real" | "Integer" | "Boolean"
    causality: str  # parameter | calculatedParameter | input | output | local
    variability: str  # constant | fixed | tunable | discrete | continuous
    description: str
    unit: Optional[str] = None
    display_unit: Optional[str] = None
    start: Any = None
    initial: Optional[str] = None
    min: Optional[float] = None
    max: Optional[float] = None
    depends_on: tuple[str, ...] = ()
    check: Optional[Callable[[Any], None]] = None
    value_reference: int = field(default=-1)
