"""The one registry of analytic-vs-render checks, run by ``tests/physics`` and by ``lenssim validate``.

A check is a function ``fn(render, quick) -> list[Record]`` registered with :func:`register`
under a unique name, together with the quantity it measures, the formula and its source, and
the reason for its tolerance. It renders through lenssim's API (``render(data, *overrides,
sensor=None)`` returns a :class:`lenssim.rendering.renderer.RenderResult`), measures with
:mod:`lenssim.validation.measure`, and returns one :class:`Record` per comparison it makes:
the headline comparison and every supporting assertion (the noise bound that makes a pass
meaningful, the "this check can fail" counter-test). A test in ``tests/physics`` calls
:func:`run_check` and asserts that every record passed; ``lenssim validate`` runs them all and
writes the report (:mod:`lenssim.validation.report`).

``quick`` asks for the check's quick settings (smaller renders or fewer samples) where its
tolerance derivation allows: the noise record of the check is computed from the quick render
itself, so quick settings that were too noisy would fail rather than pass by luck.

Checks live in the modules listed in :data:`MODULES`, imported by :func:`discover`; nothing here
imports Mitsuba (the renders go through the ``render`` callable).
"""

from __future__ import annotations

import importlib
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

#: The modules that define checks, in report order.
MODULES = (
    "lenssim.validation.registry.projection",
    "lenssim.validation.registry.distortion",
    "lenssim.validation.registry.fisheye",
    "lenssim.validation.registry.parallel_projection",
    "lenssim.validation.registry.motion_blur",
    "lenssim.validation.registry.rolling_shutter",
    "lenssim.validation.registry.reciprocity",
    "lenssim.validation.registry.vanishing_points",
    "lenssim.validation.registry.homography",
    "lenssim.validation.registry.calibration",
    "lenssim.validation.registry.depth_of_field",
    "lenssim.validation.registry.exposure",
    "lenssim.validation.registry.crosscheck",
    "lenssim.validation.registry.xml_equivalence",
    "lenssim.validation.registry.diffraction",
    "lenssim.validation.registry.bokeh",
    "lenssim.validation.registry.optical_vignetting",
    "lenssim.validation.registry.flat_field",
    "lenssim.validation.registry.sensor",
    "lenssim.validation.registry.colorchecker",
    "lenssim.validation.registry.demosaic",
    "lenssim.validation.registry.lens_system",
)

#: Analytic-vs-render tests that are not yet in the registry (asserted only by tests/physics).
NOT_YET_MIGRATED = {
    "tests/rendering/test_variant.py": "scalar_rgb and llvm_ad_spectral on axis: E = πL·sin²α",
    "tests/scene/test_bsdf.py": "a conductor mirror reflects a uniform emitter unchanged",
    "tests/test_outputs.py": "reproducibility: same scene and seed, bit-identical image.exr",
}

Render = Callable[..., object]
"""``render(data: dict, *overrides: str, sensor=None, variant_override=None) -> RenderResult``
(``variant_override``: a check that needs another variant than the run's, e.g. spectral)."""


@dataclass
class Record:
    """One comparison of a measured value with its analytic prediction (or with a bound).

    ``kind`` says how ``error`` and ``passed`` follow from the numbers:

    * ``"rel"``: error = measured / analytic − 1, passed when |error| < tolerance;
    * ``"abs"``: error = measured − analytic, passed when |error| < tolerance;
    * ``"below"``: a bound, passed when measured < tolerance (error = measured);
    * ``"above"``: a bound that must be exceeded ("the check can fail"), passed when
      measured > tolerance.
    """

    quantity: str
    formula: str
    source: str
    analytic: float | None
    measured: float
    error: float
    tolerance: float
    passed: bool
    kind: str = "rel"
    unit: str = ""
    check: str = ""
    area: str = ""
    seconds: float = 0.0
    note: str = ""

    def to_dict(self) -> dict:
        return {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()
        }


def compare(
    quantity: str,
    measured: float,
    *,
    analytic: float | None = None,
    tolerance: float,
    kind: str = "rel",
    formula: str = "",
    source: str = "",
    unit: str = "",
) -> Record:
    """Build a :class:`Record`, computing its error and verdict from ``kind``.

    Examples
    --------
    >>> r = compare("E", 1.004, analytic=1.0, tolerance=0.01)
    >>> round(r.error, 6), r.passed
    (0.004, True)
    >>> compare("blur", 0.5, tolerance=0.3, kind="below").passed
    False
    """
    measured = float(measured)
    tolerance = float(tolerance)
    if kind == "rel":
        error = measured / float(analytic) - 1.0
        passed = abs(error) < tolerance
    elif kind == "abs":
        error = measured - float(analytic)
        passed = abs(error) < tolerance
    elif kind == "below":
        error, passed = measured, measured < tolerance
    elif kind == "above":
        error, passed = measured, measured > tolerance
    else:
        raise ValueError(f"compare: kind must be rel, abs, below or above, not {kind!r}")
    return Record(
        quantity=quantity,
        formula=formula,
        source=source,
        analytic=None if analytic is None else float(analytic),
        measured=measured,
        error=float(error),
        tolerance=tolerance,
        passed=bool(passed) and not math.isnan(measured),
        kind=kind,
        unit=unit,
    )


@dataclass(frozen=True)
class Check:
    """A registered check: what it measures, against what, and why its tolerance is what it is."""

    name: str
    area: str
    quantity: str
    formula: str
    source: str
    tolerance: str
    test: str
    fn: Callable[[Render, bool], list[Record]] = field(repr=False)
    quick: str = "same settings as the full run"
    full_only: bool = False
    """True: ``--quick`` skips the check (``quick`` says why and what covers it meanwhile)."""


class NotRun(Exception):
    """Raised by a check that cannot run here because an optional dependency is missing (the
    message says which and how to install it, e.g. "needs rayoptics (pip install
    'lenssim[test]')"). :func:`run_check` records it as :attr:`CheckResult.not_run`:
    ``lenssim validate`` lists the check as not run, not as failed; a test still fails."""


@dataclass
class CheckResult:
    """What :func:`run_check` returns: the check, its records and the lines a test prints.

    ``not_run``: why the check did not run (a :class:`NotRun` message), else None. A check that
    did not run has neither passed nor failed (:attr:`passed` and :attr:`failed` are both False).
    """

    check: Check
    records: list[Record]
    seconds: float
    lines: list[str]
    error: str | None = None
    not_run: str | None = None

    @property
    def passed(self) -> bool:
        return (
            self.not_run is None
            and self.error is None
            and bool(self.records)
            and all(r.passed for r in self.records)
        )

    @property
    def failed(self) -> bool:
        return self.not_run is None and not self.passed


CHECKS: dict[str, Check] = {}


def register(
    name: str,
    *,
    area: str,
    quantity: str,
    formula: str,
    source: str,
    tolerance: str,
    test: str,
    quick: str = "same settings as the full run",
    full_only: bool = False,
):
    """Decorator: register ``fn(render, quick) -> list[Record]`` as the check ``name``.

    Keyword arguments bound with :func:`functools.partial` are how one function serves several
    cases (register the partial with :func:`add`).
    """

    def deco(fn):
        add(Check(name, area, quantity, formula, source, tolerance, test, fn, quick, full_only))
        return fn

    return deco


def add(check: Check) -> Check:
    """Add ``check`` to :data:`CHECKS`; names are unique."""
    if check.name in CHECKS:
        raise ValueError(f"validation registry: check {check.name!r} is registered twice")
    CHECKS[check.name] = check
    return check


def discover() -> dict[str, Check]:
    """Import every module of :data:`MODULES` and return the registry (name → check)."""
    for module in MODULES:
        importlib.import_module(module)
    return CHECKS


def get(name: str) -> Check:
    discover()
    try:
        return CHECKS[name]
    except KeyError:
        raise KeyError(f"no check named {name!r}; known: {', '.join(CHECKS)}") from None


#: Set by a check to the line a test prints (``pytest -s``); see :func:`say`.
_LINES: list[str] = []


def say(line: str) -> None:
    """Record the line a check reports (the test prints it, the report shows it)."""
    _LINES.append(line)


def run_check(name: str, render: Render, quick: bool = False, *, catch: bool = False) -> CheckResult:
    """Run one check; its records carry its name, area and the seconds it took.

    With ``catch`` an exception becomes ``CheckResult.error`` (one line) instead of propagating
    (``lenssim validate`` reports it as a failed check). :class:`NotRun` (a missing optional
    dependency) always becomes ``CheckResult.not_run``; :func:`assert_passed` fails on it.
    """
    check = get(name)
    del _LINES[:]
    t0 = time.perf_counter()
    error = not_run = None
    records: list[Record] = []
    try:
        records = list(check.fn(render, quick))
    except NotRun as exc:
        not_run = str(exc).splitlines()[0]
    except Exception as exc:
        if not catch:
            raise
        error = f"{type(exc).__name__}: {exc}".splitlines()[0]
    seconds = time.perf_counter() - t0
    lines = list(_LINES)
    for r in records:
        r.check, r.area, r.seconds = check.name, check.area, seconds
        r.formula = r.formula or check.formula
        r.source = r.source or check.source
    return CheckResult(check, records, seconds, lines, error, not_run)


def assert_passed(result: CheckResult) -> None:
    """For tests: print the check's lines and assert that every record passed, naming the first
    that did not."""
    for line in result.lines:
        print(line)
    if result.not_run is not None:
        raise AssertionError(f"{result.check.name}: not run: {result.not_run}")
    if result.error is not None:
        raise AssertionError(f"{result.check.name}: {result.error}")
    assert result.records, f"{result.check.name} returned no records"
    for r in result.records:
        assert r.passed, (
            f"{result.check.name}: {r.quantity}: measured {r.measured:.6g}"
            + (f", analytic {r.analytic:.6g}" if r.analytic is not None else "")
            + f", error {r.error:.6g}, tolerance {r.tolerance:.6g} ({r.kind})"
        )
