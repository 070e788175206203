"""FMU plumbing shared by the ambex FMUs (bundled into each; the package name is project-unique)."""
from .slave import AmbexSlave, Fmi2Slave, ModelError

__all__ = ["AmbexSlave", "Fmi2Slave", "ModelError"]
