"""ambex: FMI 2.0 co-simulation of a ball bearing with an inner-race dent excited by an AMB, and its master."""
from .api import Simulation, load_system
from .component import ComponentError
from .execution import IncompatibleComponent
from .master import SimulationError, run_system
from .observers import Results

__version__ = "0.1.0"
__all__ = ["Simulation", "load_system", "run_system", "Results", "ComponentError", "SimulationError",
           "IncompatibleComponent", "__version__"]
