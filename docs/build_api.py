"""Build the API reference (HTML, from the docstrings) with pdoc; any warning fails.

Usage: ``python docs/build_api.py [OUTPUT_DIR]`` (default ``build/api``).  Every
public module of the package is documented, not only the names ``singscan``
re-exports.
"""

from __future__ import annotations

import pkgutil
import sys
import warnings
from pathlib import Path

import pdoc

import singscan


def public_modules() -> list[str]:
    """``singscan`` and each of its submodules whose name has no leading underscore."""
    names = ["singscan"]
    for info in pkgutil.walk_packages(singscan.__path__, "singscan."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return names


def main() -> int:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "build/api")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pdoc.pdoc(*public_modules(), output_directory=out)
    print(f"API reference: {out / 'index.html'} ({len(public_modules())} modules)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
