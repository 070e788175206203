#!/usr/bin/env python3
"""Build the ambex FMUs and the systems ambex.ssp and ambex-split.ssp into build/fmus/ (same as `ambex build`)."""
import sys

from ambex.bearing.build import main

if __name__ == "__main__":
    sys.exit(main())
