"""Running ambex's systems in third-party co-simulation hosts, for cross-checks and interop: libcosim
(libcosim.py), ecos's Python API and command line (ecos.py), fmu-manipulation-toolbox containers
(fmutoolbox.py). What each host needs is said at the top of its module and in the README's hosts table."""
