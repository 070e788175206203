"""The native (C) build of the five FMUs against the Python build, and in hosts that are not Python (issue 8).

The Python build is the oracle: the C port does the same floating-point operations in the same order, so the
two agree to rounding (measured: bit for bit). The FMU tests of test_fmus.py and test_split.py run against
both builds as well (FMU_BUILDS there); this module adds what only the native build promises: the same
modelDescription contents, a checked state byte format, no leaks under AddressSanitizer, any unload order
in a C host, and runs in third-party hosts with no Python in the process.
"""
from __future__ import annotations

import ctypes
import itertools
import json
import math
import os
import subprocess
import zipfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from ambex.bearing.build import NATIVE_FMUS, build_native_fmu
from ambex.bearing.reference import rms
from ambex.bearing.systems import default_system, split_system, write_default_ssp, write_split_ssp
from ambex.engine.fmi import unpacked
from ambex.engine.run import run_system
from ambex.engine.ssp import read_system
from ambex.engine.structure import drop_unmatched_optional

from conftest import FMI2_ERROR

MODELS = [s.model_identifier for s in NATIVE_FMUS]
H = 5e-5


@pytest.fixture(scope="module")
def ssps(python_fmu_dir, native_fmu_dir):
    return {build: {"default": write_default_ssp(d), "split": write_split_ssp(d)}
            for build, d in (("python", python_fmu_dir), ("native", native_fmu_dir))}


# ============================================================================ same results
PAPER_CASES = {
    "bias 1 A": ("default", "jacobi", {"BiasCurrent": {"i_bias": 1.0}}),
    "bias 0 A": ("default", "jacobi", {"BiasCurrent": {"i_bias": 0.0}}),
    "split, coupled": ("split", "coupled", {"BiasCurrent": {"i_bias": 1.0}}),
}


@pytest.mark.parametrize("case", PAPER_CASES)
def test_native_agrees_with_python_at_every_step_of_the_paper_scenario(ssps, case):
    """1.2 s at H = 5e-5 s, every output of every FMU recorded: |native - python| <= 1e-9 |python| at each
    of the 24001 rows (an output that is exactly 0 in one must be exactly 0 in the other)."""
    system, algorithm, overrides = PAPER_CASES[case]
    runs = {build: run_system(read_system(ssps[build][system]), stop_time=1.2, step_size=H, algorithm=algorithm,
                              overrides=overrides) for build in ("python", "native")}
    py, nat = runs["python"], runs["native"]
    assert py.columns == nat.columns and len(py.columns) > 20
    assert py.data.shape == nat.data.shape == (24001, len(py.columns))
    diff = np.abs(nat.data - py.data)
    with np.errstate(divide="ignore", invalid="ignore"):
        worst = np.nanmax(np.where(diff > 0, diff / np.abs(py.data), 0.0))
    print(f"{case}: largest relative difference over {py.data.size} values: {worst:.3g}")
    assert np.all(diff <= 1e-9 * np.abs(py.data)), worst
    if case == "bias 1 A":  # the scenario is not trivial: the dent shakes the pedestal
        assert np.std(py["BearingPedestal.a_y_p"][12000:]) > 0.1


@pytest.mark.parametrize("model", ["BearingPedestal", "Bearing"])
def test_native_agrees_with_python_with_unbalance_and_other_parameters(python_fmu_dir, native_fmu_dir, model):
    """Off the paper's scenario: unbalance force (the native code skips its sine and cosine when F_u = 0), a
    shifted dent, another speed, clearance and ball count; every output at every step to 1e-9 relative."""
    start = {"F_u": 5.0, "dent_phase": 1.0, "shaft_speed": 1500.0, "r_0": 5e-6, "n_balls": 9, "dent_length": 0.3e-3}
    if model == "Bearing":
        start.update({"y_p": -2e-6, "v_y_p": 1e-4, "F_MY": -30.0})
    runs = [simulate_fmu(str(d / f"{model}.fmu"), stop_time=0.1, output_interval=H, start_values=start)
            for d in (python_fmu_dir, native_fmu_dir)]
    assert runs[0].dtype.names == runs[1].dtype.names
    for name in runs[0].dtype.names:
        a, b = runs[1][name], runs[0][name]
        assert np.all(np.abs(a - b) <= 1e-9 * np.abs(b)), name
    assert np.std(runs[0]["F_bx"]) > 0


def _leaves(tree, prefix=""):
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _leaves(v, f"{prefix}.{k}")
    elif isinstance(tree, list):
        for k, v in enumerate(tree):
            yield from _leaves(v, f"{prefix}[{k}]")
    else:
        yield prefix, tree


def test_paper_numbers_identical_to_four_digits(ssps, tmp_path):
    """`ambex paper` on either build: every number of summary.json agrees to 4 significant digits."""
    from ambex.bearing import paper

    summaries = {}
    for build in ("python", "native"):
        paper.reproduce(tmp_path / build, system_path=ssps[build]["default"], progress=False, quiet=True)
        s = json.loads((tmp_path / build / "summary.json").read_text())
        for key in ("runs", "files"):  # wall times, paths
            s.pop(key)
        s["scenario"].pop("system")
        summaries[build] = dict(_leaves(s))
    py, nat = summaries["python"], summaries["native"]
    assert py.keys() == nat.keys()
    numbers = 0
    for key, value in py.items():
        if isinstance(value, float) and not isinstance(value, bool):
            assert float(f"{nat[key]:.4g}") == float(f"{value:.4g}"), (key, value, nat[key])
            numbers += 1
        else:
            assert nat[key] == value, (key, value, nat[key])
    assert numbers > 50


# ============================================================================ the same FMUs to an importer
def _variable_rows(md):
    rows = []
    for v in md.modelVariables:
        rows.append((v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.unit,
                     v.displayUnit, v.description, v.start, v.min, v.max))
    return rows


@pytest.mark.parametrize("model", MODELS)
def test_model_description_same_as_python_but_the_guid(python_fmu_dir, native_fmu_dir, model):
    py = read_model_description(str(python_fmu_dir / f"{model}.fmu"))
    nat = read_model_description(str(native_fmu_dir / f"{model}.fmu"))
    assert nat.modelName == py.modelName == model
    assert nat.guid != py.guid
    assert _variable_rows(nat) == _variable_rows(py)
    for a, b in zip(nat.outputs, py.outputs):
        assert (a.variable.name, [d.name for d in a.dependencies or []]) == \
               (b.variable.name, [d.name for d in b.dependencies or []])
    assert [u.variable.name for u in nat.initialUnknowns] == [u.variable.name for u in py.initialUnknowns]
    experiment = lambda md: [getattr(md.defaultExperiment, k) for k in ("startTime", "stopTime", "stepSize")]  # noqa
    assert experiment(nat) == experiment(py)
    assert [u.name for u in nat.unitDefinitions] == [u.name for u in py.unitDefinitions]
    assert validate_fmu(str(native_fmu_dir / f"{model}.fmu")) == []


# The C table's enums, in ambex_fmi2.h order
C_TYPES = ("Real", "Integer", "Boolean")
C_CAUSALITIES = ("parameter", "calculatedParameter", "input", "output")
C_VARIABILITIES = ("fixed", "tunable", "discrete", "continuous")


class CVariable(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p), ("type", ctypes.c_int), ("causality", ctypes.c_int),
                ("variability", ctypes.c_int), ("unit", ctypes.c_char_p), ("start", ctypes.c_double),
                ("bound", ctypes.c_int), ("min", ctypes.c_double), ("has_max", ctypes.c_int), ("max", ctypes.c_double)]


@pytest.mark.parametrize("model", MODELS)
def test_c_variable_table_matches_the_python_model_description(python_fmu_dir, native_fmu_dir, model):
    """The tables in fmu_src/native/<model>.c are written by hand: they must not drift from the Python FMU."""
    md = read_model_description(str(python_fmu_dir / f"{model}.fmu"))
    lib = ctypes.CDLL(str(unpacked(native_fmu_dir / f"{model}.fmu") / "binaries" / "linux64" / f"{model}.so"))
    lib.ambexVariables.restype = ctypes.POINTER(CVariable)
    n = ctypes.c_int()
    table = lib.ambexVariables(ctypes.byref(n))
    assert n.value == len(md.modelVariables)
    for vr, v in enumerate(sorted(md.modelVariables, key=lambda v: v.valueReference)):
        c = table[vr]
        assert v.valueReference == vr
        assert (c.name.decode(), C_TYPES[c.type], C_CAUSALITIES[c.causality], C_VARIABILITIES[c.variability],
                c.unit.decode() or None) == (v.name, v.type, v.causality, v.variability, v.unit)
        if v.start is not None:
            start = {"Real": float, "Integer": int, "Boolean": lambda s: s in ("true", "1")}[v.type](v.start)
            assert c.start == float(start), v.name
        if v.min is not None:  # an inclusive minimum in the XML is the table's "at least"
            assert c.bound == 1 and c.min == float(v.min), v.name
        assert (c.max if c.has_max else None) == (float(v.max) if v.max is not None else None), v.name


def test_each_fmu_carries_its_sources_and_they_compile(native_fmu_dir, tmp_path):
    """A partner without the repository compiles sources/ into a library that runs like the shipped binary."""
    fmu = native_fmu_dir / "BearingPedestal.fmu"
    root = ET.fromstring(zipfile.ZipFile(fmu).read("modelDescription.xml"))
    listed = {f.get("name") for f in root.find("CoSimulation").find("SourceFiles")}
    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp_path / "fmu")
    src = tmp_path / "fmu" / "sources"
    assert listed == {p.name for p in src.glob("*.c")} and "bearing_pedestal.c" in listed
    assert {"fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"} <= {p.name for p in src.glob("*.h")}
    lib = tmp_path / "fmu" / "binaries" / "linux64" / "BearingPedestal.so"
    lib.unlink()
    subprocess.run(["gcc", "-std=c99", "-O2", "-ffp-contract=off", "-shared", "-fPIC", "-o", str(lib),
                    *map(str, sorted(src.glob("*.c"))), "-lm"], check=True, cwd=src)
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(fmu) as z, zipfile.ZipFile(rebuilt, "w") as out:
        for info in z.infolist():
            data = lib.read_bytes() if info.filename.endswith("BearingPedestal.so") else z.read(info)
            out.writestr(info, data)
    a = simulate_fmu(str(rebuilt), stop_time=0.05, output=["a_y_p"])
    b = simulate_fmu(str(fmu), stop_time=0.05, output=["a_y_p"])
    assert np.array_equal(a["a_y_p"], b["a_y_p"]) and np.std(a["a_y_p"]) > 0


# ============================================================================ reference results
@pytest.fixture(scope="module")
def with_references(python_fmu_dir, native_fmu_dir, tmp_path_factory):
    """Copies of both builds' FMUs with their documentation/<model>_ref.csv, as `ambex build` writes them."""
    import shutil

    from ambex.fmubuild.reference_result import add_reference_result

    out = tmp_path_factory.mktemp("with_refs")
    for build, folder in (("python", python_fmu_dir), ("native", native_fmu_dir)):
        (out / build).mkdir()
        for model in MODELS:
            add_reference_result(Path(shutil.copy2(folder / f"{model}.fmu", out / build)), model)
    return out


def _ref(fmu: Path, model: str) -> np.ndarray:
    with zipfile.ZipFile(fmu) as z:
        text = z.read(f"documentation/{model}_ref.csv").decode()
    lines = text.splitlines()
    names = [n.strip('"') for n in lines[0].split(",")]
    data = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    return names, data


@pytest.mark.parametrize("model", MODELS)
def test_reference_results_reproduced_by_fmpy_in_both_builds(with_references, model):
    """Each FMU's documentation/<model>_ref.csv (its DefaultExperiment) is what fmpy gets when it simulates
    the FMU again; and the native FMU's reference equals the Python FMU's (two independent implementations)
    to 1e-9 relative at every row."""
    refs = {}
    for build in ("python", "native"):
        fmu = with_references / build / f"{model}.fmu"
        names, ref = _ref(fmu, model)
        de = read_model_description(str(fmu)).defaultExperiment
        again = simulate_fmu(str(fmu), stop_time=float(de.stopTime), output_interval=float(de.stepSize),
                             output=names[1:])
        assert len(again) == len(ref) > 1000
        for k, name in enumerate(names):
            np.testing.assert_array_equal(again[name], ref[:, k], err_msg=f"{build} {name}")
        refs[build] = ref
    assert np.all(np.abs(refs["native"] - refs["python"]) <= 1e-9 * np.abs(refs["python"]))


# ============================================================================ FMU state bytes
@pytest.fixture
def plant_state(native_fmu_dir, open_fmu):
    p = open_fmu(native_fmu_dir / "BearingPedestal.fmu", instance_name="plant")
    for _ in range(20):
        p.step(1e-4)
    state = p.fmu.getFMUstate()
    blob = bytes(p.fmu.serializeFMUstate(state))
    p.fmu.freeFMUstate(state)
    return p, blob


def test_corrupted_or_truncated_state_bytes_are_refused(plant_state):
    """Every single-bit change in a spread of positions (header, values, checksum) and every truncation
    gives fmi2Error with a message; the instance is unchanged and the intact bytes still restore."""
    p, blob = plant_state
    before = p.get_reals(["y_s", "a_y_p"])
    positions = sorted({*range(0, 64), *range(64, len(blob), 37), len(blob) - 1})
    for pos in positions:
        bad = bytearray(blob)
        bad[pos] ^= 1 << (pos % 8)
        p.log.clear()
        with pytest.raises(FMICallException) as exc:
            p.fmu.setFMUstate(p.fmu.deSerializeFMUstate(bytes(bad)))
        assert exc.value.status == FMI2_ERROR
        assert any("not an ambex FMU state" in m for m in p.log.errors()), (pos, p.log.messages)
    for size in (0, 1, 7, 8, 60, len(blob) // 2, len(blob) - 8, len(blob) - 1):
        p.log.clear()
        with pytest.raises(FMICallException):
            p.fmu.deSerializeFMUstate(blob[:size])
        assert p.log.errors(), size
    assert p.get_reals(["y_s", "a_y_p"]) == before
    p.fmu.setFMUstate(p.fmu.deSerializeFMUstate(blob))
    assert p.get_reals(["y_s", "a_y_p"]) == before


def test_reset_gives_a_fresh_instance(native_fmu_dir, open_fmu):
    """fmi2Reset, then the same start values: the same run bit for bit as a new instance."""
    outs = ["y_s", "a_y_p", "F_by"]
    a = open_fmu(native_fmu_dir / "BearingPedestal.fmu", {"m_s": 1.5, "F_MY": -40.0})
    first = []
    for _ in range(50):
        a.step(1e-4)
        first.append(a.get_reals(outs))
    a.fmu.reset()
    assert a.get("m_s") == 1.2  # back to the start value
    a.initialize({"m_s": 1.5, "F_MY": -40.0})
    a.time = 0.0
    again = []
    for _ in range(50):
        a.step(1e-4)
        again.append(a.get_reals(outs))
    assert again == first and len({tuple(r) for r in first}) > 10


def test_nan_parameter_and_refusal_in_every_model_name_the_variable(native_fmu_dir, open_fmu):
    """A NaN for the first Real parameter of every model is refused with fmi2Error naming it."""
    for model in MODELS:
        inst = open_fmu(native_fmu_dir / f"{model}.fmu", initialize=False, instance_name="inst")
        inst.setup()
        inst.enter_init()
        name = next(v.name for v in inst.md.modelVariables if v.causality == "parameter" and v.type == "Real")
        inst.log.clear()
        with pytest.raises(FMICallException) as exc:
            inst.set(**{name: math.nan})
        assert exc.value.status == FMI2_ERROR
        assert any(f"inst: {name} = nan" in m and "a finite number" in m for m in inst.log.errors()), model
        inst.exit_init()


def test_state_machine_is_enforced(native_fmu_dir, open_fmu):
    """FMI 2.0's co-simulation state machine: a call in the wrong state is fmi2Error naming the state (in the
    Python build's words), and leaves the instance able to go on."""
    p = open_fmu(native_fmu_dir / "BearingPedestal.fmu", initialize=False, instance_name="plant")

    def refused(call, pattern):
        p.log.clear()
        with pytest.raises(FMICallException) as exc:
            call()
        assert exc.value.status == FMI2_ERROR and any(pattern in m for m in p.log.errors()), p.log.messages

    refused(p.exit_init, "fmi2ExitInitializationMode is not allowed in instantiated")
    refused(lambda: p.fmu.doStep(0.0, 1e-4), "fmi2DoStep is not allowed in instantiated")
    p.setup()
    p.enter_init()
    refused(p.enter_init, "fmi2EnterInitializationMode is not allowed in initialization mode")
    refused(lambda: p.fmu.setupExperiment(startTime=0.0), "fmi2SetupExperiment is not allowed in initialization")
    p.exit_init()
    refused(p.exit_init, "fmi2ExitInitializationMode is not allowed in stepping")
    p.step(1e-4)
    p.fmu.terminate()
    refused(lambda: p.fmu.doStep(1e-4, 1e-4), "fmi2DoStep is not allowed in terminated")
    refused(lambda: p.set(F_MY=1.0), "fmi2SetReal is not allowed after fmi2Terminate (F_MY cannot be set")
    assert math.isfinite(p.get("a_y_p"))  # values can still be read
    p.fmu.reset()
    p.initialize()
    p.time = 0.0
    p.step(1e-4)
    assert math.isfinite(p.get("a_y_p"))


# ============================================================================ C hosts: ASan, unload order
# The plain C host of tests/c_host/fmi2_host.c (shared with the Python build's host tests).
def _host_script(folder: Path, system: str, where: Path, *, steps: int, state: bool, unload) -> str:
    """The C host's script for the shipped `system` ('default' or 'split') of the build in `folder`."""
    from fmi2_c_host import script, unpack

    sys_ = read_system(folder / ("ambex.ssp" if system == "default" else "ambex-split.ssp"))
    fmus = [unpack(c.name, folder / f"{c.name}.fmu", where) for c in sys_.components]
    # The connections a host wires: optional ones (sensor signals BiasCurrent does not read) only where both ends exist.
    wired, _ = drop_unmatched_optional(sys_, {f.name: f.vr for f in fmus})
    text = script(fmus, connections=[(f"{c.src}.{c.src_var}", f"{c.dst}.{c.dst_var}") for c in wired.connections],
                  stop_time=steps * H, step_size=H, unload=[(fmus[k].name, 20) for k in unload])
    if state:  # after the run, before the first unload
        lines = text.splitlines()
        at = next(i for i, line in enumerate(lines) if line.startswith(("unload", "end")))
        lines[at:at] = [f"state {f.name}" for f in fmus]
        text = "\n".join(lines) + "\n"
    return text, [f.name for f in fmus]


@pytest.fixture(scope="module")
def asan(tmp_path_factory):
    """The native FMUs and the C host, both built with AddressSanitizer and UBSan."""
    from fmi2_c_host import SOURCE

    from ambex.fmubuild.shim import fmi2_headers
    from ambex.toolchain import compile_c

    out = tmp_path_factory.mktemp("asan")
    flags = ("-O1", "-g", "-fsanitize=address,undefined", "-fno-omit-frame-pointer")
    in_systems = {c.name for system in (default_system(out), split_system(out)) for c in system.components}
    for source in NATIVE_FMUS:
        if source.model_identifier in in_systems:
            build_native_fmu(source, out, extra_flags=flags)
    write_default_ssp(out)
    write_split_ssp(out)
    host = compile_c([SOURCE], out / "fmi2_host_asan", shared=False, include_dirs=[fmi2_headers()], flags=flags,
                     link=["-ldl", "-lpthread", "-lm"])
    return out, host


@pytest.mark.parametrize("system, n", [("default", 3), ("split", 4)])
def test_address_sanitizer_finds_nothing_in_a_short_co_simulation(asan, tmp_path, system, n):
    """200 steps, then per FMU a state round trip through bytes, corrupted and truncated bytes and a step at the
    wrong time refused, fmi2Reset and initialization again, then free and dlclose one by one: AddressSanitizer,
    UBSan and LeakSanitizer report nothing."""
    from fmi2_c_host import run_host

    folder, host = asan
    text, _ = _host_script(folder, system, tmp_path, steps=200, state=True, unload=range(n))
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1",
           "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1"}
    run = run_host(host, text, env)
    assert run.returncode == 0 and run.stdout.rstrip().endswith("DONE"), run.stdout[-2000:] + run.stderr[-3000:]
    assert run.stdout.count("STATE ") == n and run.stdout.count("UNLOADED ") == n
    assert "Sanitizer" not in run.stderr and "runtime error" not in run.stderr, run.stderr[-3000:]


@pytest.fixture(scope="module")
def plain_host(tmp_path_factory):
    from fmi2_c_host import build_host

    return build_host(tmp_path_factory.mktemp("host"))


@pytest.mark.parametrize("system, n", [("default", 3), ("split", 4)])
def test_freeing_the_fmus_in_every_order_with_the_others_alive(native_fmu_dir, ssps, plain_host, tmp_path, system, n):
    """The C host frees and dlcloses the FMUs one by one, in each of the n! orders (one process each), stepping
    the others 20 steps after every unload: no crash, every call fmi2OK. No Python variable in its environment."""
    from fmi2_c_host import run_host

    for order in itertools.permutations(range(n)):
        text, names = _host_script(native_fmu_dir, system, tmp_path / "".join(map(str, order)), steps=50,
                                   state=False, unload=order)
        run = run_host(plain_host, text, {"PATH": os.environ.get("PATH", "/usr/bin:/bin")}, timeout=60)
        assert run.returncode == 0 and run.stdout.rstrip().endswith("DONE"), (order, run.stdout[-2000:], run.stderr)
        assert [line.split()[1] for line in run.stdout.splitlines() if line.startswith("UNLOADED")] == \
               [names[k] for k in order]


# ============================================================================ third-party hosts
HOST_STOP = 0.6
HOST_WINDOW = (0.3, 0.6)


@pytest.fixture(scope="module")
def master_rms(ssps):
    res = run_system(read_system(ssps["native"]["default"]), stop_time=HOST_STOP, step_size=H,
                     record=["BearingPedestal.a_y_p"])
    return rms(res.window(*HOST_WINDOW)["BearingPedestal.a_y_p"])


def test_native_system_in_fmpy(ssps, master_rms):
    """fmpy's own SSP simulation of build/fmus/native/ambex.ssp: a_y_p RMS within 1 % of the ambex master."""
    from fmpy.ssp.simulation import simulate_ssp

    r = simulate_ssp(str(ssps["native"]["default"]), stop_time=HOST_STOP, step_size=H)
    t = r["time"]
    a = r["BearingPedestal.a_y_p"][(t >= HOST_WINDOW[0] - 1e-9) & (t <= HOST_WINDOW[1] + 1e-9)]
    ratio = rms(a) / master_rms
    print(f"fmpy / ambex master a_y_p RMS: {ratio:.5f}")
    assert abs(ratio - 1.0) < 0.01


def test_native_system_in_the_ecos_command_line(ssps, master_rms, tmp_path):
    """The ecos CLI (C++, from the ecospy wheel) runs the native ambex.ssp with nothing Python in its
    environment (PATH, HOME and LD_LIBRARY_PATH for tbb only); a_y_p RMS within 1 % of the ambex master."""
    import sys

    from ambex.hosts.ecos import run_ecos_cli

    env = {"PATH": "/usr/bin:/bin", "LD_LIBRARY_PATH": str(Path(sys.prefix) / "lib"), "HOME": str(tmp_path)}
    run = run_ecos_cli(ssps["native"]["default"], HOST_STOP, H, [("BearingPedestal", "a_y_p")], env=env,
                       workdir=tmp_path)
    t, a = run.result["time"], run.result["BearingPedestal.a_y_p"]
    a = a[(t >= HOST_WINDOW[0] - 1e-9) & (t <= HOST_WINDOW[1] + 1e-9)]
    assert len(a) == 6001
    ratio = rms(a) / master_rms
    print(f"ecos CLI / ambex master a_y_p RMS: {ratio:.5f}")
    assert abs(ratio - 1.0) < 0.01


# ============================================================================ the build switch
@pytest.fixture
def shipped(python_fmu_dir, native_fmu_dir, tmp_path, monkeypatch):
    """A current build/fmus (both builds, their systems, the source stamp) in a temporary folder."""
    import shutil

    from ambex.bearing import build

    out = tmp_path / "fmus"
    for src, dst in ((python_fmu_dir, out), (native_fmu_dir, out / "native")):
        dst.mkdir(parents=True)
        for model in MODELS:
            shutil.copy2(src / f"{model}.fmu", dst)
        write_default_ssp(dst)
        write_split_ssp(dst)
    (out / build.STAMP).write_text(build.source_digest())
    monkeypatch.setattr(build, "default_out_dir", lambda: out)
    return out


def test_build_switch_of_the_api_and_the_cli(shipped, tmp_path, capsys):
    import ambex
    from ambex.cli import main

    guids = {read_model_description(str(f)).guid: build for build, folder in (("python", shipped),
                                                                               ("native", shipped / "native"))
             for f in folder.glob("*.fmu")}
    assert len(guids) == 2 * len(MODELS)
    for build, expected in (("python", "python"), ("native", "native"), (None, "python")):
        sim = ambex.load_system("default", build=build)
        used = {guids[read_model_description(str(c.fmu_path)).guid] for c in sim.system.components}
        assert used == {expected}, build
    out = tmp_path / "run"
    assert main(["run", "default", "--build", "native", "--stop-time", "0.01", "--quiet", "--out", str(out)]) == 0
    assert (out / "results.csv").is_file()
    assert main(["run", str(shipped / "ambex.ssp"), "--build", "native", "--quiet"]) == 2
    assert main(["paper", "--system", str(shipped / "ambex.ssp"), "--build", "native", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "applies to the shipped system only" in err and "Traceback" not in err
    with pytest.raises(ValueError, match="build = 'c' is outside its allowed range: one of python, native"):
        ambex.load_system("default", build="c")

@pytest.mark.parametrize("model", ["BearingPedestal", "Bearing"])
def test_native_agrees_with_python_with_every_defect_kind_on_the_6205(python_fmu_dir, native_fmu_dir, model):
    """Issue 11: the 6205 preset with an inner-race dent, an outer-race dent at 6 o'clock and a ball dent at
    once, unbalance; every output at every step to 1e-9 relative, and the calculated f_2BSF alike."""
    start = {"bearing": 6205, "shaft_speed": 1797.0, "F_u": 100.0, "dent_length": 0.18e-3,
             "defect1_kind": 1, "defect1_length": 0.18e-3, "defect1_angle": -1.5707963267948966,
             "defect2_kind": 2, "defect2_length": 0.3e-3, "defect2_angle": 0.4}
    if model == "Bearing":
        start.update({"y_p": -2e-6, "v_y_p": 1e-4, "F_MY": -30.0})
    md = read_model_description(str(python_fmu_dir / f"{model}.fmu"))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"] + ["f_2BSF"]
    runs = [simulate_fmu(str(d / f"{model}.fmu"), stop_time=0.05, output_interval=H, start_values=start,
                         output=outputs) for d in (python_fmu_dir, native_fmu_dir)]
    for name in runs[0].dtype.names:
        a, b = runs[1][name], runs[0][name]
        assert np.all(np.abs(a - b) <= 1e-9 * np.abs(b)), name
    assert np.std(runs[0]["F_bx"]) > 0
