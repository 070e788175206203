"""The co-simulation engine: what is connected (structure, ssp), the FMI import layer (interface: an imported
FMU's variables and the one compatibility check; fmi: instances and buffers), how components are wired and
stepped (execution, whose docstring is the protocol algorithms, the native tracer and the observers use;
algorithms, coupled, native), what is recorded (observers) and the run (run, simulation). Nothing in this
package knows about bearings; tests/test_layout.py enforces that."""
