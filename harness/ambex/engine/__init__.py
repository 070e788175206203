"""The co-simulation engine: what is connected (structure, ssp), the FMI import layer (fmi), how components
are wired and stepped (execution, algorithms, coupled, native), what is recorded (observers) and the run
(run, simulation). Nothing in this package knows about bearings; tests/test_layout.py enforces that."""
