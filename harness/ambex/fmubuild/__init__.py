"""Build-time tools for FMUs: the pythonfmu status shim and its C source. Never bundled into an FMU."""
