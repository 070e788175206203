"""The shipped systems: the paper's plant + AMB + bias current, wired as in the paper (eqs. 18-26)."""
from __future__ import annotations

from pathlib import Path

from ..engine.structure import Component, DefaultExperiment, SystemStructure, connections_from_pairs

PAPER_EXPERIMENT = DefaultExperiment(start_time=0.0, stop_time=1.2, step_size=5e-5)

# The paper's scenario (Fig. 5): 1800 rpm, l = 0.2 mm, bias current 1 A; the other values are the FMUs'
# defaults (Tables 1 and 2), bound explicitly where they define the scenario.
DEFAULT_CONNECTIONS = (
    ("BiasCurrent.i1", "AmbActuator.i1"),
    ("BiasCurrent.i2", "AmbActuator.i2"),
    ("BearingPedestal.dx_sp", "AmbActuator.dx"),
    ("BearingPedestal.dy_sp", "AmbActuator.dy"),
    ("AmbActuator.F_MX", "BearingPedestal.F_MX"),
    ("AmbActuator.F_MY", "BearingPedestal.F_MY"),
)


def default_system(fmu_dir: Path) -> SystemStructure:
    fmu_dir = Path(fmu_dir)
    return SystemStructure(
        name="ambex",
        components=[
            Component("BearingPedestal", fmu_dir / "BearingPedestal.fmu",
                      {"shaft_speed": 1800.0, "dent_length": 0.2e-3, "h_max": 5e-6}),
            Component("AmbActuator", fmu_dir / "AmbActuator.fmu", {}),
            Component("BiasCurrent", fmu_dir / "BiasCurrent.fmu", {"i_bias": 1.0, "t_on": 0.0}),
        ],
        connections=connections_from_pairs(DEFAULT_CONNECTIONS),
        experiment=PAPER_EXPERIMENT,
    )


def write_default_ssp(fmu_dir: Path) -> Path:
    from ..engine.ssp import write_ssp
    return write_ssp(default_system(fmu_dir), Path(fmu_dir) / "ambex.ssp")


# The same plant cut at the bearing (issue 5): shaft and balls in Bearing.fmu, the pedestal in Pedestal.fmu,
# exchanging force and motion every communication step. Replace Pedestal by a model of your own with
# SystemStructure.replace_component("Pedestal", path); run it with the "coupled" algorithm (see coupled.py).
SPLIT_CONNECTIONS = (
    ("BiasCurrent.i1", "AmbActuator.i1"),
    ("BiasCurrent.i2", "AmbActuator.i2"),
    ("Bearing.dx_sp", "AmbActuator.dx"),
    ("Bearing.dy_sp", "AmbActuator.dy"),
    ("AmbActuator.F_MX", "Bearing.F_MX"),
    ("AmbActuator.F_MY", "Bearing.F_MY"),
    ("Bearing.F_bx", "Pedestal.F_bx"),
    ("Bearing.F_by", "Pedestal.F_by"),
    ("Pedestal.x_p", "Bearing.x_p"),
    ("Pedestal.y_p", "Bearing.y_p"),
    ("Pedestal.v_x_p", "Bearing.v_x_p"),
    ("Pedestal.v_y_p", "Bearing.v_y_p"),
)


def split_system(fmu_dir: Path) -> SystemStructure:
    """The paper's scenario with the plant split into Bearing.fmu and Pedestal.fmu (same parameters)."""
    fmu_dir = Path(fmu_dir)
    return SystemStructure(
        # An identifier (OMSimulator refuses "ambex-split"); the file stays ambex-split.ssp.
        name="ambex_split",
        components=[
            Component("Bearing", fmu_dir / "Bearing.fmu",
                      {"shaft_speed": 1800.0, "dent_length": 0.2e-3, "h_max": 5e-6}),
            # No parameters bound: a user's pedestal FMU needs only the connected inputs and outputs.
            Component("Pedestal", fmu_dir / "Pedestal.fmu", {}),
            Component("AmbActuator", fmu_dir / "AmbActuator.fmu", {}),
            Component("BiasCurrent", fmu_dir / "BiasCurrent.fmu", {"i_bias": 1.0, "t_on": 0.0}),
        ],
        connections=connections_from_pairs(SPLIT_CONNECTIONS),
        experiment=PAPER_EXPERIMENT,
    )


def write_split_ssp(fmu_dir: Path) -> Path:
    from ..engine.ssp import write_ssp
    return write_ssp(split_system(fmu_dir), Path(fmu_dir) / "ambex-split.ssp")
