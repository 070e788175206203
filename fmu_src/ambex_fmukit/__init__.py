"""FMU plumbing shared by the ambex FMUs (bundled into each; the package name is project-unique)."""
from ._version import __version__
from .requirements import check_required

check_required()  # before anything imports numpy: say what to install rather than fail on an import

from .slave import AmbexSlave, Fmi2Slave, ModelError  # noqa: E402

__all__ = ["AmbexSlave", "Fmi2Slave", "ModelError", "__version__"]
