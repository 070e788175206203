"""One description of an imported FMU (engine.interface) and one compatibility rule set (check_fit)."""
from __future__ import annotations

import importlib
import warnings

import pytest

from ambex import IncompatibleComponent
from ambex.bearing.build import FMUS
from ambex.bearing.systems import default_system
from ambex.engine.execution import Execution
from ambex.engine.interface import parse_bool, read_interface
from ambex.engine.simulation import Simulation
from ambex.engine.ssp import read_system, write_ssd


@pytest.mark.parametrize("source", FMUS, ids=[s.model_identifier for s in FMUS])
def test_the_imported_description_is_what_the_fmu_kit_declared(fmu_paths, source):
    """VarSpec (the FMU kit's declaration) -> modelDescription.xml (pythonfmu + the kit's to_xml) ->
    Variable (the engine's reading): name, type, causality, variability, unit and, for outputs, the direct
    dependencies survive the round trip."""
    module = importlib.import_module(source.script.removesuffix(".py"))
    slave = getattr(module, source.model_identifier)(instance_name="probe")
    interface = read_interface(fmu_paths[source.model_identifier])
    assert interface.model_identifier == source.model_identifier
    declared = {n: s for n, s in slave.specs.items()}
    assert set(interface.variables) == set(declared)
    for name, spec in declared.items():
        var = interface.variables[name]
        assert (var.type, var.causality, var.variability, var.unit) == \
            (spec.type, spec.causality, spec.variability, spec.unit), name
        if spec.causality == "output":
            assert interface.inputs_affecting(name) == set(spec.depends_on), name


def _ssd_with(tmp_path, fmu_dir, old: str, new: str):
    """The default system's SSD (next to its FMUs) with one connection's XML changed."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r".*unit 'N/m1\.5'")  # known: no integer base unit
        ssd = write_ssd(default_system(fmu_dir), tmp_path / "SystemStructure.ssd")
    text = ssd.read_text()
    assert old in text
    ssd.write_text(text.replace(old, new))
    return ssd


def test_a_unit_mismatch_is_refused_alike_on_reading_swapping_and_running(tmp_path, fmu_dir, fmu_paths):
    """BearingPedestal.dx_sp (m) into AmbActuator.i1 (A): the SSD reader, Simulation.replace and Execution
    apply the same rules and give the same message (before, the reader checked only that the names exist)."""
    expected = "unit 'm' of BearingPedestal.dx_sp does not match unit 'A' of AmbActuator.i1"
    ssd = _ssd_with(tmp_path, fmu_dir, 'startElement="BiasCurrent" startConnector="i1"',
                    'startElement="BearingPedestal" startConnector="dx_sp"')
    with pytest.raises(IncompatibleComponent, match=expected):
        read_system(ssd)
    system = read_system(ssd, check_fmus=False)
    with pytest.raises(IncompatibleComponent, match=expected):
        Execution(system)
    # A replacement is judged by the same rules: a plant FMU where the current source was.
    sim = Simulation(default_system(fmu_dir))
    with pytest.raises(IncompatibleComponent, match=r"BiasCurrent \(BearingPedestal.fmu\): has no variable 'i1'"):
        sim.replace("BiasCurrent", fmu_paths["BearingPedestal"])
    assert sim.system.component("BiasCurrent").fmu_path == fmu_paths["BiasCurrent"]  # nothing changed


def test_a_causality_mismatch_is_refused_on_reading(tmp_path, fmu_dir):
    ssd = _ssd_with(tmp_path, fmu_dir, 'endElement="AmbActuator" endConnector="i1"',
                    'endElement="AmbActuator" endConnector="F_MX"')
    with pytest.raises(IncompatibleComponent, match=r"AmbActuator.F_MX: causality is 'output', connection "
                                                    r"BiasCurrent.i1 -> AmbActuator.F_MX needs an input"):
        read_system(ssd)


@pytest.mark.parametrize("text, value", [("true", True), (" TRUE ", True), ("1", True), ("yes", True),
                                         ("false", False), ("0", False), ("off", False), (True, True), (0, False)])
def test_booleans_are_read_one_way(text, value):
    assert parse_bool(text) is value


@pytest.mark.parametrize("text", ["2", "maybe", "", 0.5, None])
def test_what_is_not_a_boolean_is_refused(text):
    with pytest.raises(ValueError, match="is not a Boolean"):
        parse_bool(text, "X.flag")


def test_an_ssv_boolean_goes_through_the_same_reading(tmp_path, fmu_dir):
    """An SSD's ssv:Boolean values are read by the same rule as `--set` and Simulation.set."""
    ssd = _ssd_with(tmp_path, fmu_dir, "", "")
    text = ssd.read_text()
    assert '<ssv:Parameter name="t_on">' in text
    ssd.write_text(text.replace('<ssv:Parameter name="t_on">',
                                '<ssv:Parameter name="wrong"><ssv:Boolean value="maybe"/></ssv:Parameter>'
                                '<ssv:Parameter name="t_on">'))
    with pytest.raises(ValueError, match=r"parameter 'wrong'.*'maybe' is not a Boolean"):
        read_system(ssd)
