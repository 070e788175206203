"""ambex: FMI 2.0 co-simulation of a ball bearing with an inner-race dent excited by an AMB, and its master.

The package has three homes:

- `ambex.engine`: the co-simulation engine (system structure, SSP, the FMI import layer, execution,
  algorithms, observers, native loop, the run); it knows nothing about bearings;
- `ambex.bearing`: the bearing application (the shipped systems, the monolithic reference, the paper
  reproduction, the FMU build, the diagnose command);
- `ambex.diagnosis`: signal analysis on arrays (envelope spectra, fault families), knowing neither FMI nor
  the engine's result files.

This module is the facade most users need: `load_system` (which also knows the shipped "default" system),
`Simulation`, `run_system`, `Results` and the errors.
"""
from pathlib import Path

# Imported on first use (PEP 562), so that `ambex` (the command) is running, with its Ctrl-C handling, before
# numpy, fmpy and the engine are loaded: Ctrl-C during those imports is then an exit 130, not a traceback.
_LAZY = {"IncompatibleComponent": ".engine.interface", "ComponentError": ".engine.fmi", "Results": ".engine.observers",
         "SimulationError": ".engine.run", "run_system": ".engine.run", "Simulation": ".engine.simulation"}


def __getattr__(name: str):
    import importlib
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
    elif name == "__version__":  # the one version string, kept with the FMU kit (see ambex_fmukit/_version.py)
        value = importlib.import_module("ambex_fmukit._version").__version__
    elif name in ("engine", "bearing", "diagnosis", "hosts", "fmubuild", "cli"):  # `import ambex; ambex.engine...`
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module 'ambex' has no attribute {name!r}")
    globals()[name] = value
    return value


__all__ = ["Simulation", "load_system", "run_system", "reference", "Results", "ComponentError", "SimulationError",
           "IncompatibleComponent", "__version__"]


def load_system(path: "Path | str | None" = None, *, build: str | None = None) -> "Simulation":
    """Load an .ssp archive or an .ssd file (next to its FMUs); None or "default": the shipped system,
    built first if build/fmus is missing or older than the sources.

    `build` chooses the FMUs of the shipped system: "python" (pythonfmu, the default) or "native" (C, no
    Python inside the FMUs; same variables and results, faster). It applies to "default" only.
    """
    from .engine import simulation

    if path is None or str(path) == "default":
        from .bearing.build import DEFAULT_BUILD, default_ssp_path
        path = default_ssp_path(build_if_missing=True, build=build or DEFAULT_BUILD)
    elif build is not None:
        raise ValueError(f"build = {build!r} applies to the shipped system only, not to {path}")
    return simulation.load_system(path)


def reference(sim: "Simulation", *, stop_time: float | None = None, step_size: float | None = None,
              overrides: dict | None = None) -> "Results":
    """The paper's physics of `sim`'s system integrated monolithically (no FMU boundary); see
    `ambex.bearing.reference.simulate_reference`."""
    from .bearing.reference import simulate_reference

    exp = sim.system.experiment
    return simulate_reference(sim.system, stop_time=stop_time or exp.stop_time or 1.2,
                              step_size=step_size or exp.step_size or 5e-5, start_time=exp.start_time,
                              overrides=overrides)
