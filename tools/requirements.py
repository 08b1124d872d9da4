"""Print lenssim's requirements from pyproject.toml, one a line, for ``make setup``.

``opticalglass`` and ``rayoptics`` declare PySide6 (Qt, about 675 MB) as a requirement, yet the
modules lenssim and its tests use (``opticalglass.glassfactory``, ``rayoptics.optical``,
``rayoptics.raytr``, ``rayoptics.zemax``, ...) never import Qt; pip has no way to drop one
dependency of a package. So ``make setup`` installs

1. every requirement except those two normally (``--exclude``), and
2. those two with ``pip install --no-deps`` (``--only``); the modules of theirs that lenssim imports
   need only packages that pyproject.toml lists explicitly next to them.

Usage::

    python tools/requirements.py [--extra NAME ...] [--exclude NAME ... | --only NAME ...]

Self-references (``lenssim[calibrate,dask]``) are expanded. Standard library only (tomllib).
"""

from __future__ import annotations

import argparse
import re
import sys
import tomllib
from pathlib import Path

_NAME = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)(\[[^\]]*\])?")


def _canonical(name: str) -> str:
    """PEP 503 normalised project name."""
    return re.sub(r"[-_.]+", "-", name).lower()


def requirements(pyproject: Path, extras: list[str]) -> list[str]:
    """The project's dependencies plus those of ``extras``, self-references expanded, in order.

    Parameters
    ----------
    pyproject : Path
        The pyproject.toml to read.
    extras : list of str
        Optional-dependency groups to include.

    Returns
    -------
    list of str
        Requirement strings as written in pyproject.toml, without duplicates.
    """
    project = tomllib.loads(pyproject.read_text())["project"]
    own = _canonical(project["name"])
    optional = project.get("optional-dependencies", {})
    out: list[str] = []
    seen_extras: set[str] = set()

    def add(reqs: list[str]) -> None:
        for req in reqs:
            m = _NAME.match(req)
            if m and _canonical(m.group(1)) == own:
                for extra in (m.group(2) or "[]")[1:-1].split(","):
                    if extra.strip() and extra.strip() not in seen_extras:
                        seen_extras.add(extra.strip())
                        add(optional[extra.strip()])
            elif req not in out:
                out.append(req)

    add(project.get("dependencies", []))
    for extra in extras:
        if extra not in seen_extras:
            seen_extras.add(extra)
            add(optional[extra])
    return out


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; prints the selected requirements."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    root = Path(__file__).resolve().parent.parent
    ap.add_argument("--pyproject", type=Path, default=root / "pyproject.toml")
    ap.add_argument("--extra", nargs="*", default=[])
    group = ap.add_mutually_exclusive_group()
    group.add_argument("--exclude", nargs="*", default=[])
    group.add_argument("--only", nargs="*", default=None)
    args = ap.parse_args(argv)
    reqs = requirements(args.pyproject, args.extra)
    names = {_canonical(_NAME.match(r).group(1)): r for r in reqs}
    if args.only is not None:
        wanted = [_canonical(n) for n in args.only]
        missing = [n for n in wanted if n not in names]
        if missing:
            print(f"{args.pyproject}: no requirement named {', '.join(missing)}", file=sys.stderr)
            return 2
        reqs = [names[n] for n in wanted]
    else:
        drop = {_canonical(n) for n in args.exclude}
        reqs = [r for r in reqs if _canonical(_NAME.match(r).group(1)) not in drop]
    print("\n".join(reqs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
