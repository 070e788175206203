"""A master algorithm for stiffly coupled components: multirate sub-stepping with a trapezoidal input hold.

The problem (issue 5). Cut at the bearing, the plant becomes two FMUs exchanging force and motion through
a very stiff contact (about 1e7 N/m per loaded ball against 1-2 kg). A contact force pulse lasts only a
few outer steps of 5e-5 s, so holding it constant over a step (Jacobi, Gauss-Seidel) misplaces a large
part of its impulse: the pedestal acceleration is off by 10-30 %.

The algorithm. Components are split into *strongly coupled groups* and the rest:

- the rest (here the AMB and its current source) step once per outer step H with the inputs of time t,
  as in Jacobi, and their outputs are held over H;
- each group is advanced over H in `substeps` inner steps h = H / substeps. Within an inner step its
  members step one after the other (Gauss-Seidel). A member stepped later takes, for every input coming
  from a member already stepped, the *mean* of that output at the start and at the end of the inner step
  (a trapezoidal hold: the impulse of the force over the step is exact to second order, where a held
  start or end value is first order). Between inner steps the group's outputs are refreshed and routed
  as at any communication point.

Why this and not iteration. Holding the force by its trapezoidal mean already brings the split plant
within about 1 % of the combined one at H itself, and a few inner steps take it to 0.1 % and below; it
needs nothing from an FMU but plain inputs and doStep. Iterating with rollback (fmi2Get/SetFMUstate)
would need state support from a user's FMU and, in this project's Python FMUs, a state copy per
iteration that costs more than the inner steps.

Finding the groups. Without the `group` option, two components form (part of) a group when they are
connected both ways and both are *dynamic*: each has at least one output that does not depend directly
on its inputs (a state). A purely algebraic component such as the AMB actuator (every output depends on
its inputs at the same instant) is never grouped: it is evaluated at the outer communication points.
The members of a group are ordered so that a member whose outputs to the group depend directly on its
inputs from the group (the bearing: force from displacement) steps first, and the one that integrates
those outputs (the pedestal: motion from force) second, taking their trapezoidal mean.

What a group member needs. Plain FMI 2.0 co-simulation: real inputs and doStep. It is stepped with the
constant inner step H / substeps throughout the run, so canHandleVariableCommunicationStepSize is not
needed; an FMU that cannot take that step size fails in doStep with an error naming it. No FMU state
support is needed. Its ModelStructure must not claim that its motion outputs depend directly on the force
inputs (an FMU that lists no dependencies says exactly that, by FMI's default): otherwise the loop is a
genuine algebraic loop, which Execution reports before the run. A pedestal should offer its velocity
as well as its displacement: Bearing.fmu uses the velocity inputs to move the pedestal on over a step
(a first-order hold). Without them (velocity inputs left at 0, or Bearing.pedestal_linear = false) the
displacement is held and more inner steps are needed; measured on the paper's case at H = 5e-5 s
(a_y_p RMS / BPFI envelope / time-domain error against the combined plant): 6.7 / 2.1 / 11 % with 2
substeps, 1.3 / 0.3 / 2.0 % with 10 (with velocities and the default 2 substeps: 0.17 / 0.13 / 0.24 %).
If no group is found (and none is named), every component steps once per H as in Jacobi; `group` in
the results' metadata then is empty.

Options (also recorded in the results' metadata as `algorithm_options`): `substeps` (default 2: an
inner step of 2.5e-5 s at H = 5e-5 s), `group` (names, a list or "A,B"; default: detected), `hold`
("mean", the trapezoidal hold, or "end", plain Gauss-Seidel within the group). Pass an instance to
ambex.run_system(algorithm=Coupled(substeps=10)); the name "coupled" gives the defaults.
"""
from __future__ import annotations

from .execution import Execution


class Coupled:
    """Jacobi at the outer step for loosely coupled components, inner Gauss-Seidel sub-steps with a
    trapezoidal hold for strongly coupled groups (see the module docstring)."""

    name = "coupled"

    def __init__(self, substeps: int = 2, group: list[str] | str | None = None, hold: str = "mean"):
        if not (isinstance(substeps, int) and substeps >= 1):
            raise ValueError(f"coupled: substeps = {substeps!r} must be an integer >= 1")
        if hold not in ("mean", "end"):
            raise ValueError(f"coupled: hold = {hold!r} must be 'mean' (trapezoidal) or 'end' (plain Gauss-Seidel)")
        if isinstance(group, str):
            group = [g.strip() for g in group.replace("+", ",").split(",") if g.strip()]
        self.substeps = substeps
        self.requested_group = list(group) if group is not None else None
        self.hold = hold
        self.groups: list[list[str]] = []
        self._ex = None

    @property
    def options(self) -> dict:
        return {"substeps": self.substeps, "hold": self.hold,
                "group": [list(g) for g in self.groups] if self._ex is not None else self.requested_group,
                "group_source": "option" if self.requested_group is not None else "detected"}

    # ------------------------------------------------------------------ set-up
    def initialize(self, ex: Execution) -> None:
        """Find the groups, order them and precompute their routes (after Execution.initialize, before stepping)."""
        if self.requested_group is not None:
            unknown = [n for n in self.requested_group if n not in ex.names]
            if unknown:
                raise ValueError(f"coupled: group names unknown components {', '.join(unknown)} "
                                 f"(components: {', '.join(ex.names)})")
            groups = [list(self.requested_group)] if len(self.requested_group) > 1 else []
        else:
            groups = detect_groups(ex)
        self.groups = [order_group(ex, g) for g in groups]
        grouped = {n for g in self.groups for n in g}
        self._outer = [n for n in ex.names if n not in grouped]
        self._plans = [self._plan(ex, g) for g in self.groups]
        self._ex = ex

    def _plan(self, ex: Execution, members: list[str]):
        # Per member, the routes from group members stepped before it: these get the trapezoidal hold.
        held = {n: ex.routes_into(n, sources=set(members[:i])) for i, n in enumerate(members)}
        # Refresh at inner points, as Execution.evaluation restricted to the group (a member listed twice, a
        # loop cut, is first only read). Inputs from outside the group are held, so nothing read later
        # changes an input already set, and no late setting of inputs (as in Execution.refresh) is needed.
        members_set = set(members)
        evaluation = [(e.name, e.set_inputs) for e in ex.evaluation if e.name in members_set]
        late = [n for n in members if not ex.has_feedthrough(n)]
        return members, held, evaluation, late

    # ------------------------------------------------------------------ stepping
    traceable = True  # the same calls every step (engine.native repeats them in C)

    def step(self, ex: Execution, t: float, h: float) -> None:
        if self._ex is None:  # stepped without initialize (run_system calls it once per run)
            self.initialize(ex)
        for n in self._outer:  # inputs of time t, outputs held over H for the groups
            ex.do_step(n, t, h)
        m = self.substeps
        hi = h / m
        mean = self.hold == "mean"
        for members, held, evaluation, late in self._plans:
            for j in range(m):
                tj = t + j * hi
                snap = {n: ex.take(held[n]) for n in members if held[n]}
                for n in members:
                    if held[n]:
                        ex.set_inputs_held(n, held[n], snap[n], mean, tj)
                    ex.do_step(n, tj, hi)
                    ex.read_outputs(n, tj + hi)
                if j < m - 1:  # an inner communication point: route within the group, outer inputs held
                    t_next = tj + hi
                    for n, set_first in evaluation:
                        if set_first:
                            ex.set_inputs(n, t_next)
                        ex.read_outputs(n, t_next)
                    for n in late:
                        ex.set_inputs(n, t_next)
        ex.refresh(t + h)


def detect_groups(ex: Execution) -> list[list[str]]:
    """Groups of dynamic components connected both ways (union of such pairs), in system order."""
    links = {(c.src, c.dst) for c in ex.connections if c.src != c.dst}
    dynamic = {n: ex.is_dynamic(n) for n in ex.names}
    parent = {n: n for n in ex.names}

    def root(n):
        while parent[n] != n:
            parent[n] = parent[parent[n]]
            n = parent[n]
        return n

    paired = set()
    for a, b in links:
        if (b, a) in links and dynamic[a] and dynamic[b]:
            parent[root(a)] = root(b)
            paired.update((a, b))
    groups: dict[str, list[str]] = {}
    for n in ex.names:
        if n in paired:
            groups.setdefault(root(n), []).append(n)
    return list(groups.values())


def order_group(ex: Execution, members: list[str]) -> list[str]:
    """Step first the members whose outputs to the group depend directly on their inputs from it."""
    among = set(members)
    first = [n for n in members if ex.feeds_directly(n, among)]
    return first + [n for n in members if n not in first]
