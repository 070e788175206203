# The one version string of ambex: pyproject.toml, ambex.__version__ and every FMU read it from here.
__version__ = "0.1.0"
