"""Running ambex's systems in third-party co-simulation hosts (libcosim, ...), for cross-checks and interop."""
