"""FMU build tools, never bundled into an FMU: the one FMU builder (builder.py), pythonfmu's workarounds
with the C status shim (shim.py, fmi2_status_shim.c; the engine uses their exit-time clean-up), and the
zip rewriting they share (zips.py)."""
