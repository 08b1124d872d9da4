"""Build the API reference from the docstrings with pdoc; fail on any warning pdoc raises.

``make docs`` runs this; CI runs ``make docs`` after ``make test``. The output goes to
``build/api/`` (not committed). Every module of the package is documented, numpydoc style.

Usage: ``python tools/build_docs.py [OUTPUT_DIR]``
"""

from __future__ import annotations

import importlib
import pkgutil
import sys
import warnings
from pathlib import Path


def modules() -> list[str]:
    """Every module of the lenssim package, the package itself first."""
    import lenssim

    names = ["lenssim"]
    for info in pkgutil.walk_packages(lenssim.__path__, prefix="lenssim."):
        if not info.name.endswith("__main__"):  # running it would start the CLI
            names.append(info.name)
    return names


def specs() -> list[str]:
    """What to hand pdoc: the package and its direct children (pdoc walks a subpackage's modules
    itself, and warns when a module is named twice)."""
    return [n for n in modules() if n.count(".") <= 1]


def main(argv: list[str]) -> int:
    out = Path(argv[1] if len(argv) > 1 else "build/api")
    import lenssim

    # The package's public names are imported lazily; pdoc reads a module's __dict__, so resolve
    # them first (each is cached in the module on first access).
    for name in lenssim.__all__:
        getattr(lenssim, name)
    for name in modules():
        importlib.import_module(name)

    import pdoc
    import pdoc.render

    pdoc.render.configure(docformat="numpy", show_source=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pdoc.pdoc(*specs(), output_directory=out)
    ours = [w for w in caught if "pdoc" in str(w.filename) or "lenssim" in str(w.message)]
    for w in ours:
        print(f"docs: warning: {w.message}", file=sys.stderr)
    if ours:
        print(f"docs: {len(ours)} warning(s); the API reference must build cleanly", file=sys.stderr)
        return 1
    print(f"docs: API reference for {len(modules())} modules in {out}/index.html")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
