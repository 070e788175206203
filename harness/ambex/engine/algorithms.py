"""Fixed-step co-simulation algorithms: how time advances, given an Execution's primitives.

They hold each input constant over a communication step (zero-order hold) and route values at every
communication point. An algorithm is an object with `name` and `step(ex, t, h)`, and optionally
`initialize(ex)` (called once after Execution.initialize), `options` (a dict for the results' metadata)
and `traceable` (its step makes the same calls every step, so the native loop can repeat them). It uses
`ex` only through the protocol in execution.py's docstring.
"""
from __future__ import annotations

from .execution import Execution


class Jacobi:
    """Every component steps from t to t + H with the inputs of time t; then all values are routed."""

    name = "jacobi"
    traceable = True  # the same calls every step: engine.native can repeat them in C

    def step(self, ex: Execution, t: float, h: float) -> None:
        for n in ex.names:
            ex.do_step(n, t, h)
        ex.refresh(t + h)


class GaussSeidel:
    """Components step one after the other (Execution.step_order); each takes the newest outputs of
    the components stepped before it in the same communication step."""

    name = "gauss-seidel"
    traceable = True

    def step(self, ex: Execution, t: float, h: float) -> None:
        stepped = set()
        for n in ex.step_order:
            if ex.sources(n) & stepped:  # a source is already at t + h: take its newest outputs
                ex.set_inputs(n, t)
            ex.do_step(n, t, h)
            ex.read_outputs(n, t + h)
            stepped.add(n)
        ex.refresh(t + h, read=False)


class ClassicJacobi:
    """Textbook Jacobi, as libcosim's fixed_step_algorithm does it: every component steps, then every
    output is copied to the inputs it drives. A direct-feedthrough component's outputs are then those of
    the inputs it had during the step, so a loop through it (plant -> AMB -> plant) lags one step more
    than with `Jacobi`, which re-evaluates such outputs at the new time before routing."""

    name = "jacobi-classic"
    traceable = True

    def step(self, ex: Execution, t: float, h: float) -> None:
        for n in ex.names:
            ex.do_step(n, t, h)
        for n in ex.names:
            ex.read_outputs(n, t + h)
        for n in ex.names:
            ex.set_inputs(n, t + h)


from .coupled import Coupled  # noqa: E402  (multirate, for stiffly coupled FMU pairs; see coupled.py)

ALGORITHMS = {"jacobi": Jacobi, "gauss-seidel": GaussSeidel, "jacobi-classic": ClassicJacobi, "coupled": Coupled}


def make_algorithm(name: str):
    try:
        return ALGORITHMS[name]()
    except KeyError:
        raise ValueError(f"unknown algorithm {name!r}; choose one of: {', '.join(ALGORITHMS)}") from None
