#!/usr/bin/env python3
"""Build BearingPedestal.fmu, AmbActuator.fmu, BiasCurrent.fmu and ambex.ssp into build/fmus/."""
import sys

from ambex.bearing.build import main

if __name__ == "__main__":
    sys.exit(main())
