"""Independent oracles the validation checks compare lenssim with (optional dependencies).

:mod:`lenssim.validation.oracles.rayoptics_oracle` wraps rayoptics (M. J. Hayford's lens-design
package), which is in the ``test`` extra, not a runtime dependency. Import it through
:func:`load_rayoptics`: it raises :class:`lenssim.validation.registry.NotRun` (the check is
reported as not run, not as failed) when rayoptics or opticalglass cannot be imported. Only
rayoptics' GUI-free modules are imported (never ``rayoptics.environment`` or
``rayoptics.gui.appcmds``, which import Qt/PySide6).
"""

from __future__ import annotations

#: What a check that needs rayoptics says when it is not installed.
RAYOPTICS_MISSING = "needs rayoptics (pip install 'lenssim[test]')"


def load_rayoptics():
    """The module :mod:`lenssim.validation.oracles.rayoptics_oracle`, after checking that rayoptics
    and opticalglass import.

    Raises
    ------
    lenssim.validation.registry.NotRun
        rayoptics (or opticalglass) is not installed.
    """
    try:
        import opticalglass  # noqa: F401
        import rayoptics  # noqa: F401
    except ImportError as exc:
        from lenssim.validation.registry import NotRun

        raise NotRun(RAYOPTICS_MISSING) from exc
    import lenssim.validation.oracles.rayoptics_oracle as module

    return module
