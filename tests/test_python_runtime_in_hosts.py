"""The Python-built FMUs in hosts nobody here wrote: a C program, and plain fmpy without ambex.

- a C host (tests/c_host/fmi2_host.c: dlopen, a Jacobi master, no Python of its own) runs the three FMUs
  of ambex.ssp and frees and dlcloses them in each of the 6 orders, stepping the others on in between;
  a_y_p's RMS agrees with `ambex run` (the Python master);
- in that host every call of a thread runs in one Python thread state (a probe FMU reports
  PyThreadState_GetID), and a shim built with pythonfmu's per-call behaviour shows the difference;
- plain fmpy in fresh virtual environments without ambex: the five FMUs one after another (each folder
  deleted by fmpy before the next) and interleaved give identical results; without numba the FMU warns
  at fmi2Instantiate; bad environments fail fmi2Instantiate with a message saying what to set.
"""
from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from fmi2_c_host import build_host, python_env, run_host, script, unpack  # noqa: E402
from fmu_factory import THREAD_STATE_PROBE, build_test_fmu  # noqa: E402
from venvs import make_venv  # noqa: E402

from ambex.fmubuild.shim import compile_shim, default_libpython  # noqa: E402

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the shim is built for linux64 only")

STOP, STEP = 0.01, 5e-5  # 200 communication steps of the paper's system
ORDERS = list(itertools.permutations(("BearingPedestal", "AmbActuator", "BiasCurrent")))


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    return build_host(tmp_path_factory.mktemp("c_host"))


@pytest.fixture(scope="module")
def paper_system(fmu_dir):
    from ambex.bearing.systems import default_system

    return default_system(fmu_dir)


@pytest.fixture(scope="module")
def ambex_rms(paper_system) -> float:
    """RMS of BearingPedestal.a_y_p over the steps of `ambex run` (the Python master, Jacobi)."""
    import numpy as np

    from ambex import run_system

    res = run_system(paper_system, stop_time=STOP, step_size=STEP, algorithm="jacobi",
                     record=["BearingPedestal.a_y_p"])
    a = res["BearingPedestal.a_y_p"][res.time > 0.5 * STEP]
    assert len(a) == round(STOP / STEP)
    return float(np.sqrt(np.mean(a ** 2)))


def _paper_script(system, where: Path, unload) -> str:
    from ambex.bearing.systems import DEFAULT_CONNECTIONS

    fmus = [unpack(c.name, c.fmu_path, where) for c in system.components]
    return script(fmus, starts={c.name: c.parameters for c in system.components}, connections=DEFAULT_CONNECTIONS,
                  record=["BearingPedestal.a_y_p"], stop_time=STOP, step_size=STEP,
                  unload=[(name, 3) for name in unload])


@pytest.mark.parametrize("order", ORDERS, ids=["-".join(o) for o in ORDERS])
def test_c_host_unloads_the_fmus_in_any_order(host, paper_system, ambex_rms, order, tmp_path):
    run = run_host(host, _paper_script(paper_system, tmp_path, order), python_env())
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert [line.split()[1] for line in run.stdout.splitlines() if line.startswith("UNLOADED")] == list(order)
    assert run.stdout.rstrip().endswith("DONE")
    [(rms, _)] = run.records().values()
    # Two masters (C here, Python in ambex) of the same Jacobi scheme on the same FMUs.
    assert rms == pytest.approx(ambex_rms, rel=0.01)
    assert rms > 1.0  # m/s^2: the dent excites the pedestal (not a run of zeros)


PROBE_STEPS = 40


@pytest.fixture(scope="module")
def probe_fmu(tmp_path_factory):
    return build_test_fmu(THREAD_STATE_PROBE, "ThreadStateProbe", tmp_path_factory.mktemp("probe"))


def _probe(host, probe_fmu, where: Path, threads: int, per_call: bool) -> dict[str, tuple[float, int]]:
    """{output: (rms, distinct values)} of the probe over PROBE_STEPS steps run in `threads` host threads."""
    fmu = unpack("ThreadStateProbe", probe_fmu, where)
    if per_call:
        compile_shim(fmu.unzip_dir / "binaries/linux64/ThreadStateProbe.so", default_libpython(),
                     per_call_thread_state=True)
    outputs = ["thread_state_id", "thread_states_alive"]
    run = run_host(host, script([fmu], record=[f"ThreadStateProbe.{name}" for name in outputs],
                                stop_time=PROBE_STEPS * 0.1, step_size=0.1, threads=threads), python_env())
    assert run.returncode == 0, run.stdout + run.stderr
    assert f"samples {PROBE_STEPS}" in run.stdout
    records = run.records()
    return {name: records[("ThreadStateProbe", fmu.vr[name])] for name in outputs}


@pytest.mark.parametrize("threads", [0, 1], ids=["main-thread", "second-thread"])
def test_one_python_thread_state_per_host_thread(host, probe_fmu, tmp_path, threads):
    got = _probe(host, probe_fmu, tmp_path, threads, per_call=False)
    assert got["thread_state_id"][1] == 1  # every getReal of every step ran in the same thread state
    # The interpreter's states: the initializing (main) thread's, and the stepping thread's if another.
    assert got["thread_states_alive"] == (1.0 + threads, 1)


def test_states_of_exited_host_threads_are_deleted(host, probe_fmu, tmp_path):
    got = _probe(host, probe_fmu, tmp_path, 10, per_call=False)
    assert got["thread_state_id"][1] == 10  # one state per host thread
    assert got["thread_states_alive"] == (2.0, 1)  # main + the running thread: the exited ones are gone


def test_per_call_thread_states_are_what_the_shim_removes(host, probe_fmu, tmp_path):
    # pythonfmu's own Ensure/Release in a host thread without a Python thread state: a new one each call.
    got = _probe(host, probe_fmu, tmp_path, 1, per_call=True)
    assert got["thread_state_id"][1] == PROBE_STEPS


# --------------------------------------------------------------------------------------------- bad environments
@pytest.fixture(scope="module")
def bias_current(fmu_paths, tmp_path_factory):
    """BiasCurrent.fmu unpacked, with a host script that instantiates and steps it."""
    fmu = unpack("BiasCurrent", fmu_paths["BiasCurrent"], tmp_path_factory.mktemp("bias"))
    return fmu, script([fmu], stop_time=0.001, step_size=5e-4)


def _instantiate_fails(host, bias_current, **env) -> str:
    _, text = bias_current
    run = run_host(host, text, python_env(**env))
    assert run.returncode == 3, run.stdout + run.stderr  # exit(3) after a NULL instance: no crash, no abort
    assert "INSTANTIATE NULL BiasCurrent" in run.stdout
    [message] = [line for line in run.stdout.splitlines() if line.startswith("LOG BiasCurrent 4 ")]
    return message


def test_the_environment_used_by_the_bad_cases_works(host, bias_current):
    _, text = bias_current
    run = run_host(host, text, python_env())
    assert run.returncode == 0 and "STEPPED 2 steps" in run.stdout, run.stdout + run.stderr


def test_unloadable_ambex_libpython_is_an_error_not_a_fallback(host, bias_current):
    message = _instantiate_fails(host, bias_current, AMBEX_LIBPYTHON="/nonexistent/libpython3.so")
    assert "AMBEX_LIBPYTHON=/nonexistent/libpython3.so" in message and "Set AMBEX_LIBPYTHON to" in message


def test_ambex_libpython_that_is_not_python(host, bias_current):
    message = _instantiate_fails(host, bias_current, AMBEX_LIBPYTHON="libm.so.6")
    assert "is not a libpython" in message and "AMBEX_LIBPYTHON" in message


def test_pythonhome_pointing_at_a_virtual_environment(host, bias_current):
    venv = Path(sys.prefix)
    assert (venv / "pyvenv.cfg").is_file()  # the tests run in one
    message = _instantiate_fails(host, bias_current, PYTHONHOME=str(venv))
    assert f"PYTHONHOME={venv} is a virtual environment" in message and "Unset PYTHONHOME" in message


def test_python_that_cannot_start_fails_instantiate(host, bias_current, tmp_path):
    # A home that looks complete but whose encodings package is broken: only Python's initialization
    # finds out (pythonfmu's Py_Initialize would abort the host here: "Fatal Python error: init_fs_encoding").
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    encodings = tmp_path / "home" / "lib" / f"python{version}" / "encodings"
    encodings.mkdir(parents=True)
    (encodings / "__init__.py").write_text("raise ImportError('broken on purpose')\n")
    message = _instantiate_fails(host, bias_current, PYTHONHOME=str(tmp_path / "home"))
    assert "could not start" in message and "init_fs_encoding" in message and "Set PYTHONHOME" in message


CTYPES_HOST = textwrap.dedent('''
    """fmi2Instantiate through ctypes only (no fmpy, no numpy): print the log and whether it worked."""
    import ctypes, sys
    unzip, model_id, guid = sys.argv[1:4]
    LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
    @LOGGER
    def logger(env, name, status, category, message):
        print(f"LOG {status} {message.decode()}", flush=True)
    class Callbacks(ctypes.Structure):
        _fields_ = [("logger", LOGGER), ("allocateMemory", ctypes.c_void_p), ("freeMemory", ctypes.c_void_p),
                    ("stepFinished", ctypes.c_void_p), ("componentEnvironment", ctypes.c_void_p)]
    libc = ctypes.CDLL(None)
    callbacks = Callbacks(logger, ctypes.cast(libc.calloc, ctypes.c_void_p), ctypes.cast(libc.free, ctypes.c_void_p))
    lib = ctypes.CDLL(f"{unzip}/binaries/linux64/{model_id}.so")
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                    ctypes.POINTER(Callbacks), ctypes.c_int, ctypes.c_int]
    c = lib.fmi2Instantiate(b"probe", 1, guid.encode(), f"file://{unzip}/resources".encode(),
                            ctypes.byref(callbacks), 0, 0)
    print("INSTANTIATED" if c else "INSTANTIATE NULL", flush=True)
''')


def test_missing_numpy_fails_instantiate_saying_what_to_install(bias_current, tmp_path):
    fmu, _ = bias_current
    python = make_venv(tmp_path / "bare", [])  # a Python without numpy (nor fmpy: ctypes is the host)
    (tmp_path / "host.py").write_text(CTYPES_HOST)
    proc = subprocess.run([str(python), str(tmp_path / "host.py"), str(fmu.unzip_dir), fmu.model_identifier,
                           fmu.guid], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.rstrip().endswith("INSTANTIATE NULL")
    assert "this FMU needs numpy>=" in proc.stdout and "python -m pip install 'numpy>=" in proc.stdout
    assert "PYTHONPATH" in proc.stdout


# --------------------------------------------------------------------------------------------- plain fmpy
FMPY_RUNS = textwrap.dedent('''
    """The five ambex FMUs in one plain-fmpy process: one after another, then all interleaved."""
    import json, sys
    import fmpy
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    paths = json.loads(sys.argv[1])
    stop, step = 0.002, 5e-5
    n = round(stop / step)
    sequential = {}
    for name, path in paths.items():  # fmpy deletes each FMU's folder before the next starts
        res = fmpy.simulate_fmu(path, stop_time=stop, step_size=step, output_interval=step)
        sequential[name] = {column: float(res[column][-1]) for column in res.dtype.names if column != "time"}

    slaves = {}
    for name, path in paths.items():
        md = read_model_description(path)
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        outputs = [v for v in md.modelVariables if v.causality == "output"]
        slaves[name] = (s, outputs)
    for k in range(n):  # every FMU one step, in turn, on simulate_fmu's time grid
        for s, _ in slaves.values():
            s.doStep(k * step, (k + 1) * step - k * step)
    interleaved = {}
    for name, (s, outputs) in reversed(list(slaves.items())):
        values = s.getReal([v.valueReference for v in outputs])
        interleaved[name] = {v.name: float(x) for v, x in zip(outputs, values)}
        s.terminate()
        s.freeInstance()
    md = read_model_description(paths["BiasCurrent"])
    i_bias = float(next(v.start for v in md.modelVariables if v.name == "i_bias"))
    print(json.dumps({"sequential": sequential, "interleaved": interleaved, "i_bias": i_bias}))
''')


def test_plain_fmpy_without_ambex_runs_the_five_fmus_in_one_process(fmu_paths, tmp_path):
    python = make_venv(tmp_path / "venv", ["fmpy", "numpy", "numba"])
    probe = subprocess.run([str(python), "-c", "import importlib.util as u; print(u.find_spec('ambex'), "
                            "u.find_spec('ambex_model'), u.find_spec('pythonfmu'))"], capture_output=True, text=True)
    assert probe.stdout.split() == ["None", "None", "None"]  # nothing of ambex's (nor pythonfmu) installed
    (tmp_path / "runs.py").write_text(FMPY_RUNS)
    # BearingPedestal first: its folder is gone when Bearing and Pedestal import the physics (the old failure).
    order = ["BearingPedestal", "Bearing", "Pedestal", "AmbActuator", "BiasCurrent"]
    proc = subprocess.run([str(python), str(tmp_path / "runs.py"), json.dumps({n: str(fmu_paths[n]) for n in order})],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    out = json.loads(proc.stdout.splitlines()[-1])
    # Both ways through the one interpreter give the same numbers: no FMU sees another's modules or state.
    assert out["interleaved"] == out["sequential"]
    assert out["sequential"]["BiasCurrent"]["i1"] == out["i_bias"]  # the bias current with no input
    assert all(math.isfinite(v) for values in out["sequential"].values() for v in values.values())


def test_without_numba_instantiate_warns_and_the_description_says_so(fmu_paths, tmp_path):
    from fmpy import read_model_description

    description = read_model_description(str(fmu_paths["BiasCurrent"])).description
    assert "numba>=" in description and "recommended" in description and "numpy>=" in description
    python = make_venv(tmp_path / "venv", ["fmpy", "numpy"])
    run = textwrap.dedent('''
        import sys
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        md = read_model_description(sys.argv[1])
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]), modelIdentifier="BiasCurrent",
                      instanceName="nonumba")
        s.instantiate(loggingOn=False)
        print("INSTANTIATED", flush=True)
        s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
        s.doStep(0.0, 1e-3)
        print("STEPPED", flush=True)
        s.terminate(); s.freeInstance()
    ''')
    proc = subprocess.run([str(python), "-c", run, str(fmu_paths["BiasCurrent"])], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    warning = [i for i, line in enumerate(lines) if line.startswith("[WARNING]") and "numba>=" in line]
    assert warning and warning[0] < lines.index("INSTANTIATED")  # logged during fmi2Instantiate
    assert "plain Python" in lines[warning[0]] and lines[-1] == "STEPPED"


GRAVITY_PROBE = '''
from ambex_fmukit import Fmi2Slave
from ambex_model.parameters import PLANT_DEFAULTS


class {name}(Fmi2Slave):
    model_description = "Test FMU: the gravity its bundled physics package defines"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.output("g", "PLANT_DEFAULTS['g'] of the bundled ambex_model", "m/s2",
                    getter=lambda: PLANT_DEFAULTS["g"])

    def step(self, t, h):
        pass
'''


def test_fmus_of_different_builds_keep_their_own_physics(open_fmu, tmp_path):
    """Two builds whose physics differ (standard gravity, and a copy of the package on the Moon) in one
    process: each FMU computes with its own. Sharing a package name, the second would get the first's."""
    import shutil

    import ambex_model
    from ambex_model.parameters import STANDARD_GRAVITY

    moon = tmp_path / "moon" / "ambex_model"
    shutil.copytree(Path(ambex_model.__file__).parent, moon, ignore=shutil.ignore_patterns("__pycache__"))
    parameters = moon / "parameters.py"
    text = parameters.read_text()
    assert text.count('"g": STANDARD_GRAVITY,') == 1
    parameters.write_text(text.replace('"g": STANDARD_GRAVITY,', '"g": 1.62,'))  # m/s2 on the Moon
    from ambex.bearing.build import bundled_packages

    others = [p for p in bundled_packages() if p.name != "ambex_model"]  # the kit and the rest, unchanged
    earth = build_test_fmu(GRAVITY_PROBE.format(name="EarthProbe"), "EarthProbe", tmp_path / "earth")
    lunar = build_test_fmu(GRAVITY_PROBE.format(name="MoonProbe"), "MoonProbe", tmp_path / "lunar",
                           packages=[moon, *others])
    first, second = open_fmu(earth), open_fmu(lunar)
    assert first.get("g") == STANDARD_GRAVITY == 9.81
    assert second.get("g") == 1.62
    assert open_fmu(earth).get("g") == STANDARD_GRAVITY  # and the first build is still itself


def test_numba_cache_keeps_builds_apart(tmp_path):
    """Two builds with the same physics sources but different package names (the kit differs, so the tag
    does) share a numba cache folder: the second must not load code compiled for the first's module names."""
    import shutil

    from ambex.bearing.build import FMU_SRC, bundled_packages
    from ambex.fmubuild.builder import build_fmu

    model, kit, *others = bundled_packages()
    other_kit = tmp_path / "kit" / kit.name
    shutil.copytree(kit, other_kit, ignore=shutil.ignore_patterns("__pycache__"))
    with open(other_kit / "__init__.py", "a") as f:
        f.write("# another build\n")
    builds = [build_fmu(FMU_SRC / "ambex_amb_actuator.py", tmp_path / name, packages=packages)
              for name, packages in (("first", [model, kit, *others]), ("second", [model, other_kit, *others]))]
    python = make_venv(tmp_path / "venv", ["fmpy", "numpy", "numba"])
    env = {**python_env(), "AMBEX_CACHE_DIR": str(tmp_path / "cache")}
    run = "import sys, fmpy; r = fmpy.simulate_fmu(sys.argv[1], stop_time=1e-3, step_size=5e-4); print(r['F_MY'][-1])"
    forces = []
    for fmu in builds:  # each in a fresh process, the second after the first filled the cache
        proc = subprocess.run([str(python), "-c", run, str(fmu)], capture_output=True, text=True, env=env, timeout=300)
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
        forces.append(float(proc.stdout.split()[-1]))
    assert forces[0] == forces[1]  # the same physics
    # amb.py's kernels, cached once per build (package name), not shared between them
    assert len([p for p in (tmp_path / "cache" / "numba").iterdir() if p.name.startswith("amb-")]) == 2


def test_requirements_and_version_come_from_the_one_place(fmu_paths):
    """requirements.txt and the FMU version are the project's own (pyproject.toml), not typed again."""
    import zipfile
    from importlib.metadata import requires, version

    from fmpy import read_model_description

    import ambex

    declared = {r.split(">")[0].split("=")[0]: r for r in requires("ambex") if ";" not in r}
    for path in fmu_paths.values():
        with zipfile.ZipFile(path) as z:
            lines = z.read("resources/requirements.txt").decode().splitlines()
        assert lines[0] == declared["numpy"]
        assert lines[1].startswith(declared["numba"] + "  # recommended: ")
        md = read_model_description(str(path))
        assert md.coSimulation.needsExecutionTool is True
        assert md.version == ambex.__version__ == version("ambex")
