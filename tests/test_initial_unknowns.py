"""The FMUs' ModelStructure/InitialUnknowns state which inputs each initial value depends on, and say it
truthfully (issue 9): FMI 2.0 reads a missing `dependencies` as "all knowns", which made OMSimulator report
an algebraic loop through every connection of ambex.ssp.

The dependencies are measured, not copied: in initialization mode each input is moved a little from an
operating point (coil currents on, the shaft pressed into the balls) and the outputs that change are the
ones it feeds through.
"""
from __future__ import annotations

import shutil

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from ambex.bearing.systems import default_system, split_system

# operating point and step per unit of an input: currents on, pedestal 20 um below/beside the shaft (so the
# balls are loaded), a force and a velocity that are not zero
OPERATING_POINT = {"A": 1.0, "m": 2e-5, "N": 100.0, "m/s": 0.01}
RELATIVE_STEP = 0.05


def _initial_dependencies(md) -> dict[str, set[str] | None]:
    return {u.variable.name: (None if u.dependencies is None else {d.name for d in u.dependencies})
            for u in md.initialUnknowns}


@pytest.mark.parametrize("model", ["BearingPedestal", "AmbActuator", "BiasCurrent", "Bearing", "Pedestal"])
def test_initial_unknowns_name_exactly_the_inputs_that_move_them(fmu_paths, model, tmp_path):
    md = read_model_description(str(fmu_paths[model]))
    deps = _initial_dependencies(md)
    assert all(d is not None for d in deps.values()), "every InitialUnknown states its dependencies"
    by_name = {v.name: v for v in md.modelVariables}
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    for name, d in deps.items():  # dependencies are knowns: inputs and parameters
        assert all(by_name[k].causality in ("input", "parameter") for k in d), name

    unzipped = extract(str(fmu_paths[model]), unzipdir=str(tmp_path / "fmu"))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=f"deps_{model}")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        base = {v.name: OPERATING_POINT[v.unit] for v in inputs}
        fmu.setReal([v.valueReference for v in inputs], list(base.values()))
        out_vrs = [v.valueReference for v in outputs]
        before = fmu.getReal(out_vrs)
        for v in inputs:
            fmu.setReal([v.valueReference], [base[v.name] * (1 + RELATIVE_STEP)])
            after = fmu.getReal(out_vrs)
            fmu.setReal([v.valueReference], [base[v.name]])
            moved = {o.name for o, a, b in zip(outputs, after, before) if a != b}
            declared = {o.name for o in outputs if v.name in deps[o.name]}
            assert moved == declared, f"{model}: input {v.name} moves {sorted(moved)}, declared {sorted(declared)}"
        fmu.exitInitializationMode()
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipped, ignore_errors=True)


def _has_cycle(edges: dict[str, set[str]]) -> bool:
    state: dict[str, int] = {}

    def visit(n: str) -> bool:
        state[n] = 1
        for m in edges.get(n, ()):
            if state.get(m) == 1 or (m not in state and visit(m)):
                return True
        state[n] = 2
        return False

    return any(n not in state and visit(n) for n in list(edges))


def _initialization_graph(system, all_knowns: bool) -> dict[str, set[str]]:
    """Edges input -> output inside each FMU (its InitialUnknowns) and output -> input along connections."""
    edges: dict[str, set[str]] = {}
    for c in system.components:
        md = read_model_description(str(c.fmu_path))
        inputs = {v.name for v in md.modelVariables if v.causality == "input"}
        for out, d in _initial_dependencies(md).items():
            for i in (inputs if all_knowns else d & inputs):
                edges.setdefault(f"{c.name}.{i}", set()).add(f"{c.name}.{out}")
    for con in system.connections:
        edges.setdefault(f"{con.src}.{con.src_var}", set()).add(f"{con.dst}.{con.dst_var}")
    return edges


@pytest.mark.parametrize("make", [default_system, split_system], ids=["ambex", "ambex_split"])
def test_shipped_systems_have_no_algebraic_loop_at_initialization(fmu_dir, make):
    system = make(fmu_dir)
    assert not _has_cycle(_initialization_graph(system, all_knowns=False))
    # What an importer had to assume before: every output on every input, a loop through the AMB.
    assert _has_cycle(_initialization_graph(system, all_knowns=True))
