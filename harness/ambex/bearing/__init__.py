"""The bearing application on top of the engine: the shipped systems, the monolithic reference, the paper
reproduction (`ambex paper`), the FMU build (`ambex build`) and the diagnose command."""
