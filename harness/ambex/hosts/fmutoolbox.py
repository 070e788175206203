"""Build an FMU container of an SSP system with fmu-manipulation-toolbox 2.0 (one FMU that any FMI 2.0
importer runs: fmpy, the ``ecos`` command line, ...).

What the toolbox does with an ``.ssp`` (checked with fmu-manipulation-toolbox 2.0, ``Assembly.read_ssp``,
marked "alpha" there):

* It embeds the components' FMUs and links them as the SSD's connections say; ``ssd:ParameterBindings``
  are not read, and outputs become container outputs only through connections to system-level connectors.
* ambex's SSP files have no such connections, because libcosim 0.0.6 and ecos 0.7.2 refuse them; so
  :func:`build_container` declares the container's outputs itself (named ``<component>.<variable>``) and
  turns the SSP's parameter bindings (read with ambex's SSP reader) into the container's start values.
* Inside the container the embedded FMUs are stepped with the inputs of the previous communication point
  and their outputs routed after all have stepped: the ``jacobi-classic`` algorithm of ambex.
"""
from __future__ import annotations

import logging
import shutil
from pathlib import Path
from typing import Any, Sequence

__all__ = ["build_container", "ContainerError"]


class ContainerError(RuntimeError):
    pass


def _start_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def build_container(ssp_path: Path | str, outputs: Sequence[tuple[str, str]], out_dir: Path | str, *,
                    name: str | None = None, quiet: bool = True) -> Path:
    """Build ``<out_dir>/<name>.fmu`` (default name: the SSP's stem) from ``ssp_path``.

    ``outputs`` lists the ``(component, variable)`` pairs the container exposes, as outputs named
    ``"component.variable"``; every parameter binding of the SSP becomes a start value of the container.
    Returns the container's path. Raises :class:`ContainerError` with the toolbox's reason.
    """
    from fmu_manipulation_toolbox.assembly import Assembly, AssemblyError
    from fmu_manipulation_toolbox.container import FMUContainerError

    from ..engine.ssp import read_system

    ssp_path = Path(ssp_path).resolve()
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    name = name or ssp_path.stem
    system = read_system(ssp_path)
    local = out_dir / f"{name}.ssp"  # the toolbox reads the archive from, and builds into, one folder
    if local != ssp_path:
        shutil.copyfile(ssp_path, local)
    logger = logging.getLogger("fmu_manipulation_toolbox")
    level = logger.level
    if quiet:
        logger.setLevel(logging.ERROR)
    try:
        assembly = Assembly(local.name, fmu_directory=out_dir, default_step_size=system.experiment.step_size)
        root = assembly.root
        # The toolbox names the embedded FMUs after their files, in the SSD's order of components.
        if len(root.fmu_names_list) != len(system.components):
            raise ContainerError(f"{ssp_path.name}: the toolbox found {len(root.fmu_names_list)} FMUs for "
                                 f"{len(system.components)} components")
        fmu_of = {}
        for comp, fmu_name in zip(system.components, root.fmu_names_list):
            if Path(fmu_name).name != Path(comp.fmu_path).name:
                raise ContainerError(f"{ssp_path.name}: component {comp.name!r} ({Path(comp.fmu_path).name}) "
                                     f"does not match the toolbox's FMU {fmu_name!r}")
            fmu_of[comp.name] = fmu_name
        for comp, var in outputs:
            if comp not in fmu_of:
                raise ValueError(f"output {comp}.{var}: no component {comp!r} in {ssp_path.name} "
                                 f"(components: {', '.join(fmu_of)})")
            root.add_output(fmu_of[comp], var, f"{comp}.{var}")
        for comp in system.components:
            for pname, value in comp.parameters.items():
                root.add_start_value(fmu_of[comp.name], pname, _start_text(value))
        assembly.make_fmu()
    except (AssemblyError, FMUContainerError) as e:
        raise ContainerError(f"fmu-manipulation-toolbox could not build a container of {ssp_path.name}: "
                             f"{getattr(e, 'reason', e)}") from e
    finally:
        logger.setLevel(level)
    container = out_dir / f"{name}.fmu"
    if not container.is_file():
        raise ContainerError(f"fmu-manipulation-toolbox reported no error but wrote no {container}")
    return container
