"""The SSP files and FMUs in hosts nobody here wrote (issue 9), each started for real: ecos 0.7.2 (Python API
and the `ecos` command line), libcosim 0.0.6, an fmu-manipulation-toolbox 2.0 container (in fmpy and in the
`ecos` command line); OMSimulator's annotation against its importer and its schema (OMSimulator itself cannot
be installed here).

Every run is the shipped system with one non-default parameter, dent_length = 0.1 mm (the FMUs' default is
0.2 mm), for 0.2 s. Each host's vertical pedestal acceleration a_y_p must have the RMS (from 0.05 s, after
the shaft has dropped onto the balls) of ambex's run of the same SSP with the host's algorithm within 1 %;
the 0.2 mm run differs from it by more than 50 %, so a host that dropped the binding fails. Host and exit
status are checked on every run; a process that crashes after its last step fails too.
"""
from __future__ import annotations

import re
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from ambex import load_system
from ambex.bearing.reference import rms
from ambex.bearing.systems import default_system, split_system
from ambex.engine import ssp as ssp_mod
from ambex.engine.structure import DefaultExperiment

T_STOP, H = 0.2, 5e-5
DENT = 0.1e-3            # m, the FMUs' default is 0.2 mm
DEFAULT_DENT = 0.2e-3
T_WINDOW = 0.05          # s


@dataclass
class Case:
    ssp: Path
    plant: str           # the component with dent_length
    pedestal: str        # the component with a_y_p
    time: np.ndarray
    classic: dict[str, np.ndarray]
    rms_default_dent: float


def _window_rms(t, x) -> float:
    return rms(np.asarray(x)[np.asarray(t) >= T_WINDOW - 1e-9])


def _make_case(make, plant, pedestal, fmu_dir, out: Path) -> Case:
    system = make(fmu_dir)
    system.component(plant).parameters["dent_length"] = DENT
    system.experiment = DefaultExperiment(0.0, T_STOP, H)
    ssp = ssp_mod.write_ssp(system, out / f"{system.name}.ssp")
    record = [f"{pedestal}.a_y_p"] + (["Bearing.F_by"] if plant == "Bearing" else [])
    sim = load_system(ssp)
    classic = sim.run(algorithm="jacobi-classic", record=record)
    sim.set(f"{plant}.dent_length", DEFAULT_DENT)
    other = sim.run(algorithm="jacobi-classic", record=record)
    case = Case(ssp, plant, pedestal, classic.time, {k: classic[k] for k in record},
                _window_rms(other.time, other[f"{pedestal}.a_y_p"]))
    # The check can fail: the binding changes the signal far beyond the 1 % tolerance.
    assert case.rms_default_dent / _window_rms(case.time, case.classic[f"{pedestal}.a_y_p"]) > 1.5
    return case


@pytest.fixture(scope="module")
def cases(fmu_dir, tmp_path_factory) -> dict[str, Case]:
    out = tmp_path_factory.mktemp("host_ssps")
    return {"ambex": _make_case(default_system, "BearingPedestal", "BearingPedestal", fmu_dir, out),
            "ambex_split": _make_case(split_system, "Bearing", "Pedestal", fmu_dir, out)}


def _expected_a_y_p(case: Case, rereads_outputs: bool, fmu_dir: Path) -> np.ndarray:
    """ambex's jacobi-classic record of a_y_p, as a host that records it the way it does would see it.

    ecos, after routing, sets the new inputs and reads the outputs again before recording, while the
    dynamics stay those of jacobi-classic (routing uses the outputs read right after the step). Of the
    recorded outputs only the split Pedestal's a_y_p depends directly on an input: by eq. (21) it is linear
    in F_by with slope 1/m_p, so ecos records a_y_p + (F_by(t_k) - F_by(t_k-1)) / m_p.
    """
    a = case.classic[f"{case.pedestal}.a_y_p"].copy()
    if rereads_outputs and case.pedestal == "Pedestal":
        from fmpy import read_model_description
        md = read_model_description(str(fmu_dir / "Pedestal.fmu"))
        m_p = float(next(v.start for v in md.modelVariables if v.name == "m_p"))
        f_by = case.classic["Bearing.F_by"]
        a[1:] += (f_by[1:] - f_by[:-1]) / m_p
    return a


def _check(case: Case, time, a_y_p, expected, host: str) -> None:
    np.testing.assert_allclose(time, case.time, rtol=0, atol=1e-9)
    got, want = _window_rms(time, a_y_p), _window_rms(case.time, expected)
    print(f"{host}: a_y_p RMS {got:.6g} m/s2, ambex {want:.6g} m/s2 ({got / want - 1:+.2e}); "
          f"with the default dent {case.rms_default_dent:.6g} m/s2")
    assert got == pytest.approx(want, rel=0.01), host


def _run_python(code: str, out: Path, timeout: float = 300) -> dict[str, np.ndarray]:
    """Run `code` (which leaves its results in `result`, a dict of arrays) in a fresh interpreter; the
    process must exit with status 0 and no fatal error."""
    script = textwrap.dedent(code) + "\nimport numpy\nnumpy.savez(sys.argv[1], **result)\n"
    proc = subprocess.run([sys.executable, "-c", "import sys\n" + script, str(out)], capture_output=True,
                          text=True, timeout=timeout)
    assert proc.returncode == 0, f"exit status {proc.returncode}\n{proc.stderr[-3000:]}"
    assert "Fatal Python error" not in proc.stderr
    with np.load(out) as data:
        return {k: data[k] for k in data.files}


# ------------------------------------------------------------------ ecos
@pytest.mark.parametrize("name", ["ambex", "ambex_split"])
def test_ecos_python_api_runs_the_ssp_with_its_parameter_set(cases, fmu_dir, name, tmp_path):
    case = cases[name]
    result = _run_python(f"""
        from ambex.hosts.ecos import run_ecos_api
        result = run_ecos_api({str(case.ssp)!r}, {T_STOP!r}, {H!r},
                              [({case.pedestal!r}, "a_y_p"), ({case.plant!r}, "dent_length")],
                              parameter_set={ssp_mod.PARAMETER_SET!r})
        """, tmp_path / "ecos_api.npz")
    assert np.all(result[f"{case.plant}.dent_length"] == pytest.approx(DENT, rel=1e-9))
    _check(case, result["time"], result[f"{case.pedestal}.a_y_p"],
           _expected_a_y_p(case, True, fmu_dir), "ecos API")


@pytest.mark.parametrize("name", ["ambex", "ambex_split"])
def test_ecos_command_line_runs_the_ssp_with_its_parameter_set(cases, fmu_dir, name):
    from ambex.hosts.ecos import run_ecos_cli

    case = cases[name]
    run = run_ecos_cli(case.ssp, T_STOP, H, [(case.pedestal, "a_y_p"), (case.plant, "dent_length")],
                       parameter_set=ssp_mod.PARAMETER_SET)
    assert run.returncode == 0
    assert "[error]" not in run.log, run.log[-2000:]
    assert np.all(run.result[f"{case.plant}.dent_length"] == pytest.approx(DENT, rel=1e-9))
    _check(case, run.result["time"], run.result[f"{case.pedestal}.a_y_p"],
           _expected_a_y_p(case, True, fmu_dir), "ecos command line")


# ------------------------------------------------------------------ libcosim
@pytest.mark.parametrize("name", ["ambex", "ambex_split"])
def test_libcosim_runs_the_ssp_with_its_parameter_binding(cases, fmu_dir, name, tmp_path):
    case = cases[name]
    result = _run_python(f"""
        from ambex.hosts.libcosim import run_libcosim
        result = run_libcosim({str(case.ssp)!r}, {T_STOP!r}, {H!r},
                              [({case.pedestal!r}, "a_y_p"), ({case.plant!r}, "dent_length")])
        """, tmp_path / "libcosim.npz")
    assert np.all(result[f"{case.plant}.dent_length"] == DENT)
    # libcosim records the outputs read right after each step: jacobi-classic as it is.
    _check(case, result["time"], result[f"{case.pedestal}.a_y_p"],
           _expected_a_y_p(case, False, fmu_dir), "libcosim")


# ------------------------------------------------------------------ fmu-manipulation-toolbox container
CONTAINER_OUTPUTS = [("BearingPedestal", "a_y_p"), ("BearingPedestal", "a_x_p"), ("BearingPedestal", "y_p"),
                     ("AmbActuator", "F_MX"), ("AmbActuator", "F_MY")]


@pytest.fixture(scope="module")
def container(cases, tmp_path_factory) -> Path:
    from ambex.hosts.fmutoolbox import build_container
    return build_container(cases["ambex"].ssp, CONTAINER_OUTPUTS, tmp_path_factory.mktemp("container"))


def test_container_declares_the_recorded_outputs(container):
    from fmpy import read_model_description
    md = read_model_description(str(container))
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    assert outputs == {f"{c}.{v}" for c, v in CONTAINER_OUTPUTS}


def test_container_runs_in_fmpy(cases, fmu_dir, container, tmp_path):
    """The container's start values carry the SSP's bindings; its inner master is jacobi-classic."""
    case = cases["ambex"]
    result = _run_python(f"""
        from fmpy import simulate_fmu
        r = simulate_fmu({str(container)!r}, stop_time={T_STOP!r}, step_size={H!r}, output_interval={H!r},
                         output=["BearingPedestal.a_y_p"])
        result = {{"time": r["time"], "a_y_p": r["BearingPedestal.a_y_p"]}}
        """, tmp_path / "container.npz")
    _check(case, result["time"], result["a_y_p"], _expected_a_y_p(case, False, fmu_dir), "container in fmpy")


def test_container_runs_in_the_ecos_command_line(cases, fmu_dir, container):
    from ambex.hosts.ecos import run_ecos_cli

    case = cases["ambex"]
    run = run_ecos_cli(container, T_STOP, H, [("instance", "BearingPedestal.a_y_p")])
    assert run.returncode == 0
    assert "[error]" not in run.log, run.log[-2000:]
    _check(case, run.result["time"], run.result["instance.BearingPedestal.a_y_p"],
           _expected_a_y_p(case, False, fmu_dir), "container in the ecos command line")


# ------------------------------------------------------------------ OMSimulator
OMS_ANNOTATION_PATH = "ssd:Annotations/ssc:Annotation"


def _shipped_ssds(fmu_dir) -> dict[str, etree._Element]:
    return {s.name: ssp_mod.build_ssd(s).getroot() for s in (default_system(fmu_dir), split_system(fmu_dir))}


def test_omsimulator_finds_its_fixed_step_master_where_its_importer_looks(fmu_dir):
    """What OMSimulator 3.0 reads (Model::getSystemType, SystemWC::importFromSSD_SimulationInformation):
    the System's *first* ssc:Annotation, of type org.openmodelica, then oms:Annotations/
    oms:SimulationInformation/oms:FixedStepMaster with description "oms-ma" and stepSize, found by literal
    prefixes; system and component names matching ^[a-zA-Z][a-zA-Z0-9_]*$ (ComRef::isValidIdent)."""
    ident = re.compile(r"[a-zA-Z][a-zA-Z0-9_]*")
    for name, root in _shipped_ssds(fmu_dir).items():
        system = root.find("ssd:System", ssp_mod.NSMAP)
        first = system.find(OMS_ANNOTATION_PATH, ssp_mod.NSMAP)
        assert first.get("type") == "org.openmodelica"
        assert first.prefix == "ssc" and root.nsmap["oms"] == ssp_mod.OMS_NS
        master = first.find("oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster", ssp_mod.NSMAP)
        assert master.prefix == "oms" and master.get("description") == "oms-ma"
        assert float(master.get("stepSize")) == 5e-5  # the paper's communication step
        names = [root.get("name"), system.get("name")] + [c.get("name") for c in
                                                          system.findall("ssd:Elements/ssd:Component",
                                                                         ssp_mod.NSMAP)]
        assert all(ident.fullmatch(n) for n in names), names
        ssp_mod.validate_ssd(root)  # and still valid SSP 1.0


def test_ssd_refuses_a_system_name_omsimulator_refuses(fmu_dir):
    system = default_system(fmu_dir)
    system.name = "ambex-split"
    with pytest.raises(ValueError, match=r"system name 'ambex-split' is not an identifier"):
        ssp_mod.build_ssd(system)


# What OMSimulator 3.0.0's schema/oms.xsd says of oms:SimulationInformation/oms:FixedStepMaster (facts read
# from that schema, which is not copied here): the attributes description (xs:string), stepSize,
# absoluteTolerance and relativeTolerance (xs:decimal), all required. xs:decimal has no exponent: "5e-05" is
# not one (the bug this test found).
OMS_FIXED_STEP_ATTRIBUTES = {"description", "stepSize", "absoluteTolerance", "relativeTolerance"}
XS_DECIMAL = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)")


def test_omsimulator_annotation_has_what_its_schema_requires(fmu_dir):
    for name, root in _shipped_ssds(fmu_dir).items():
        info = root.find("ssd:System/" + OMS_ANNOTATION_PATH + "/oms:Annotations/oms:SimulationInformation",
                         ssp_mod.NSMAP)
        children = [c for c in info if isinstance(c.tag, str)]
        assert [etree.QName(c).localname for c in children] == ["FixedStepMaster"], name
        master = children[0]
        assert set(master.attrib) == OMS_FIXED_STEP_ATTRIBUTES, name
        for attr in OMS_FIXED_STEP_ATTRIBUTES - {"description"}:
            assert XS_DECIMAL.fullmatch(master.get(attr)), (name, attr, master.get(attr))
        assert float(master.get("stepSize")) == 5e-5
    assert not XS_DECIMAL.fullmatch("5e-05")  # the checker itself: the form a plain repr() writes is refused


def test_omsimulator_annotation_validates_against_a_given_schema(fmu_dir):
    """With AMBEX_OMSIMULATOR_XSD pointing at OMSimulator's schema/oms.xsd, validate against the file itself."""
    import os
    xsd = os.environ.get("AMBEX_OMSIMULATOR_XSD")
    if not xsd:
        return  # the facts above are checked in any case; the file is not ours to ship
    schema = etree.XMLSchema(etree.parse(xsd))
    for name, root in _shipped_ssds(fmu_dir).items():
        info = root.find("ssd:System/" + OMS_ANNOTATION_PATH + "/oms:Annotations/oms:SimulationInformation",
                         ssp_mod.NSMAP)
        assert schema.validate(info), f"{name}: {schema.error_log}"
