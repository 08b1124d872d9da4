"""Lecture figures: one function per figure, one registry, one ``make``.

Every plotted prediction comes from :mod:`lenssim.optics.analytic` (or :mod:`lenssim.geometry`,
:mod:`lenssim.calibration`), every measured point from :mod:`lenssim.validation.measure` on a
render made here; nothing is typed in.

Examples
--------
In a notebook::

    import lenssim.figures
    fig = lenssim.figures.make("aperture-sweep", quality="draft")
    lenssim.figures.save(fig, "aperture-sweep.png")

From the shell: ``lenssim figure aperture-sweep -o figures/``, ``lenssim figure --list``.
"""

from __future__ import annotations

import copy
import difflib
import io
import json
import shlex
import time
from pathlib import Path

from lenssim.figures._base import QUALITIES, Context, FigureSceneError, FigureSpec, parse_png_exposure

__all__ = [
    "FIGURES",
    "FigureOutputError",
    "FigureSceneError",
    "FigureSpec",
    "available",
    "check_out_dir",
    "check_targets",
    "make",
    "nearest",
    "save",
    "write",
]

FORMATS = ("png", "pdf", "svg")


def _registry() -> dict[str, FigureSpec]:
    from lenssim.figures import depth, lens, motion, optics, projection, sensor

    specs: list[FigureSpec] = []
    for module in (projection, optics, sensor, motion, lens, depth):
        specs += module.FIGURES
    not_built = "not built yet (issue 11 §3): the scene and the analytic model exist, the figure does not"
    done = {s.name for s in specs}
    for name, summary in _NOT_BUILT:
        if name not in done:
            specs.append(FigureSpec(name, summary, None, not_built))
    names = [s.name for s in specs]
    assert len(names) == len(set(names)), names
    return {s.name: s for s in specs}


#: Figures of the issue's list that have no function yet (listed as unavailable, never faked).
_NOT_BUILT = [
    ("intrinsics", "fx ≠ fy, principal point and skew on one render"),
    ("world-camera-frames", "a second camera's frustum and axes drawn into the scene"),
    ("homography", "a tilted target rectified with the homography from four corners"),
    ("calibration", "detected corners, true vs estimated K"),
    ("focal-length-fov", "field of view against focal length, with renders"),
    ("pinhole-vs-lens", "light gathered by a pinhole and by a lens of the same view"),
    ("vignetting-correction", "flat-field correction of a vignetted render"),
    ("bayer-pipeline", "scene, mosaic, each demosaicer, crops and CPSNR"),
    ("sensor-noise", "photon transfer curve; images across ISO at equal signal"),
    ("adc-quantisation", "the ADC's bits against the signal"),
    ("white-balance", "D65 against tungsten white balance"),
    ("colour-spaces", "a render split into RGB, HSV, YCbCr and L*a*b* channels"),
    ("rolling-shutter", "a rolling shutter's slant and bent propeller blades"),
    ("motion-blur", "pan, parallax and a moving object under a global shutter"),
]


class _Lazy(dict):
    def _fill(self):
        if not dict.__len__(self):
            self.update(_registry())

    def __getitem__(self, k):
        self._fill()
        return dict.__getitem__(self, k)

    def __iter__(self):
        self._fill()
        return dict.__iter__(self)

    def __len__(self):
        self._fill()
        return dict.__len__(self)

    def __contains__(self, k):
        self._fill()
        return dict.__contains__(self, k)

    def items(self):
        self._fill()
        return dict.items(self)

    def values(self):
        self._fill()
        return dict.values(self)

    def keys(self):
        self._fill()
        return dict.keys(self)


#: name → :class:`FigureSpec`, in the order ``--list`` and ``--all`` use.
FIGURES: dict[str, FigureSpec] = _Lazy()


def available() -> list[str]:
    """Names of the figures that can be made now."""
    return [n for n, s in FIGURES.items() if s.func is not None]


def nearest(name: str) -> str | None:
    """The registered figure name closest to ``name`` (for 'did you mean')."""
    match = difflib.get_close_matches(name, list(FIGURES), n=1, cutoff=0.0)
    return match[0] if match else None


def make(name: str, quality: str = "draft", overrides=(), png_exposure: str | None = None, command=None):
    """Make figure ``name``; returns a matplotlib Figure.

    Parameters
    ----------
    name
        A figure name (``lenssim figure --list``).
    quality
        ``test`` (tiny, for the test suite), ``draft`` (≤ 256 px renders, 16 spp) or ``final``
        (the scenes' own resolution and spp).
    overrides
        ``key.path=value`` strings applied to every scene the figure renders (before the
        figure's own series keys).
    png_exposure
        ``auto``, ``shared`` or a number: how the images of a series are exposed for display
        (default ``shared`` for series, ``auto`` for single images).
    command
        The command line to store with the figure (default: the equivalent ``lenssim figure``).

    The figure carries ``fig.lenssim_record``: the command, quality, timings, measured values and
    every rendered scene resolved with its overrides (what :func:`save` stores beside it).
    """
    if name not in FIGURES:
        hint = nearest(name)
        raise KeyError(f"unknown figure {name!r}" + (f"; did you mean {hint!r}?" if hint else ""))
    spec = FIGURES[name]
    if spec.func is None:
        raise ValueError(f"figure {name!r} is unavailable: {spec.unavailable}")
    if quality not in QUALITIES:
        raise ValueError(f"quality must be one of {', '.join(QUALITIES)}, not {quality!r}")
    if isinstance(overrides, str):
        overrides = [overrides]
    exposure = parse_png_exposure(png_exposure or ("shared" if spec.series else "auto"))
    ctx = Context(QUALITIES[quality], list(overrides), exposure, figure=name)
    t0 = time.perf_counter()
    fig = _run_checked(spec, ctx)
    seconds = time.perf_counter() - t0
    if command is None:
        parts = ["lenssim", "figure", name, "--quality", quality]
        if png_exposure is not None:
            parts += ["--png-exposure", png_exposure]
        for o in overrides:
            parts += ["--set", o]
        command = shlex.join(parts)
    from lenssim.io.outputs import versions

    fig.lenssim_record = {
        "figure": name,
        "summary": spec.summary,
        "command": command,
        "quality": quality,
        "png_exposure": exposure,
        "seconds": round(seconds, 2),
        "measured": ctx.measured,
        "versions": versions(),
        "renders": ctx.records,
    }
    return fig


def _undefined(value, path="") -> list[str]:
    """Key paths of the NaN, infinite or None values in a figure's measured record."""
    import math

    if isinstance(value, dict):
        return [p for k, v in value.items() for p in _undefined(v, f"{path}.{k}" if path else str(k))]
    if isinstance(value, (list, tuple)):
        return [p for i, v in enumerate(value) for p in _undefined(v, f"{path}[{i}]")]
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return [path]
    return []


def _run_checked(spec: FigureSpec, ctx: Context):
    """Run a figure's function; with the user's ``--set``, refuse a figure whose measurement they
    made meaningless (a measurement that fails, or comes out NaN, None or infinite) as one line,
    ``figure NAME: --set ...: (measurement): ...``, instead of writing it. numpy's floating-point
    warnings become one line each (``figure NAME: ...``) instead of numpy's own two."""
    import warnings

    import matplotlib.pyplot as plt

    from lenssim.figures._base import _at_sets, figure_scene_error
    from lenssim.scene.loader import SceneError

    where = _at_sets(ctx.overrides)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        try:
            fig = spec.func(ctx)
        except SceneError:
            raise
        except ValueError as exc:  # a measurement the user's settings left nothing to measure on
            if not ctx.overrides:
                raise
            raise figure_scene_error(
                spec.name,
                where,
                "(measurement)",
                f"{exc}; the figure cannot measure under these settings (its default scenes, "
                "without --set, are tested)",
            ) from None
    undefined = _undefined(ctx.measured)
    if undefined and ctx.overrides:
        plt.close(fig)
        raise figure_scene_error(
            spec.name,
            where,
            "(measurement)",
            f"undefined (NaN or none) under these settings: {', '.join(undefined[:3])}"
            + (f" and {len(undefined) - 3} more" if len(undefined) > 3 else "")
            + "; nothing was written",
        )
    for w in caught:
        if issubclass(w.category, RuntimeWarning):
            warnings.warn(
                f"lenssim: figure {spec.name}: {w.message} (at {Path(w.filename).name}:{w.lineno})",
                stacklevel=2,
            )
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return fig


def _metadata(fmt: str, record: dict) -> dict:
    command = record.get("command", "")
    if fmt == "png":
        return {"Software": None, "lenssim:command": command, "lenssim:figure": record.get("figure", "")}
    if fmt == "pdf":
        return {"Creator": None, "Producer": None, "CreationDate": None, "Subject": command}
    return {"Date": None, "Creator": None, "Description": command}


def figure_bytes(fig, fmt: str = "png", dpi: int | None = None) -> bytes:
    """The figure encoded as ``fmt``, deterministically (no dates, fixed SVG ids)."""
    import matplotlib

    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, not {fmt!r}")
    record = getattr(fig, "lenssim_record", {})
    if dpi is None:
        dpi = QUALITIES[record.get("quality", "draft")].dpi
    buf = io.BytesIO()
    with matplotlib.rc_context({"svg.hashsalt": "lenssim"}):
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=_metadata(fmt, record))
    return buf.getvalue()


def save(fig, path, fmt: str | None = None, dpi: int | None = None) -> tuple[Path, Path]:
    """Write the figure and its sidecar ``<stem>.json`` (command, resolved scenes) atomically."""
    from lenssim.io import to_jsonable
    from lenssim.io.atomic import atomic_write_bytes, atomic_write_text

    path = Path(path)
    fmt = fmt or path.suffix.lstrip(".") or "png"
    atomic_write_bytes(path, figure_bytes(fig, fmt, dpi))
    record = copy.deepcopy(getattr(fig, "lenssim_record", {}))
    record.pop("seconds", None)  # timings differ run to run; the sidecar stays deterministic
    for r in record.get("renders", []):
        r.pop("render_seconds", None)
    sidecar = path.with_suffix(".json")
    atomic_write_text(sidecar, json.dumps(to_jsonable(record), indent=1, sort_keys=True) + "\n")
    return path, sidecar


class FigureOutputError(Exception):
    """A figure's ``-o`` cannot be written, or a target file exists and was not written by lenssim
    (nothing is overwritten); the message is one line."""


def _ours(sidecar: Path, name: str) -> bool:
    """Whether ``sidecar`` is the JSON lenssim wrote for figure ``name`` (its record)."""
    try:
        record = json.loads(sidecar.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return (
        isinstance(record, dict)
        and record.get("figure") == name
        and isinstance(record.get("command"), str)
        and isinstance(record.get("versions"), dict)
        and isinstance(record.get("renders"), list)
    )


def check_out_dir(out_dir, what: str = "the figures and their .json sidecars") -> None:
    """Refuse (:class:`FigureOutputError`, one line) an ``-o`` that cannot be a folder the figures
    are written into: empty, a regular file, under a file, a loop of links, or not writable.

    The folder's own files are left alone (figures are written into it one file at a time, not by
    swapping the folder, so a folder of the user's files is fine). As ``render``'s
    :func:`lenssim.io.atomic.probe_output_dir` does, it creates any missing folders and a hidden
    probe file and removes them again, so a read-only place (``/proc``, a read-only mount) is
    refused before anything renders.
    """
    import contextlib
    import os
    import uuid

    from lenssim.io.atomic import (
        OutputDirError,
        _missing_ancestors,
        _remove_created_dirs,
        resolve_output_dir,
    )

    if str(out_dir).strip() == "":
        raise FigureOutputError("-o: got an empty path; expected a folder for " + what)
    try:
        final = resolve_output_dir(out_dir)
    except OutputDirError as exc:
        raise FigureOutputError(f"-o: {exc}") from None
    if final.exists() and not final.is_dir():
        raise FigureOutputError(f"-o: {out_dir} is a file; expected a folder for {what}")
    above = next((p for p in final.parents if p.exists()), None)
    if not final.exists() and above is not None and not above.is_dir():
        raise FigureOutputError(f"-o: {out_dir} cannot be created: {above} is a file, not a folder")
    created = _missing_ancestors(final)
    probe = final / f".lenssim-probe-{uuid.uuid4().hex[:8]}"
    try:
        final.mkdir(parents=True, exist_ok=True)
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        os.close(fd)
    except OSError as exc:
        raise FigureOutputError(f"-o: {out_dir} cannot be written ({exc.strerror or exc})") from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(probe)
        _remove_created_dirs(created)


def check_targets(names, out_dir=".", fmt: str = "png") -> None:
    """Refuse (:class:`FigureOutputError`) when ``out_dir`` cannot be a folder for figures
    (:func:`check_out_dir`), or when a figure's image or sidecar exists but was not
    written by lenssim: a target may be replaced only when absent, or when its ``<name>.json``
    sidecar is lenssim's own record for that figure."""
    listed = [names] if isinstance(names, str) else list(names)
    check_out_dir(
        out_dir,
        f"{listed[0]}.{fmt} and {listed[0]}.json"
        if len(listed) == 1
        else f"the figures' .{fmt} and .json files",
    )
    out_dir = Path(out_dir)
    for name in [names] if isinstance(names, str) else names:
        image, sidecar = out_dir / f"{name}.{fmt}", out_dir / f"{name}.json"
        for target in (image, sidecar):
            if target.is_dir() or target.is_symlink():
                raise FigureOutputError(f"-o: {target} is a folder or a link; nothing was written")
        if not (image.exists() or sidecar.exists()) or _ours(sidecar, name):
            continue
        target, why = (
            (sidecar, "not a lenssim figure record")
            if sidecar.exists()
            else (image, f"no lenssim sidecar {sidecar.name} beside it")
        )
        raise FigureOutputError(
            f"-o: {target} exists and was not written by lenssim ({why}); "
            "move it or choose another -o; nothing was written"
        )


def write(name: str, out_dir=".", fmt: str = "png", **kw) -> tuple[Path, Path, object]:
    """:func:`make` then :func:`save` into ``out_dir/<name>.<fmt>``; returns (path, sidecar, fig).

    Refuses (:class:`FigureOutputError`, before rendering) to replace a file lenssim did not write.
    """
    import matplotlib.pyplot as plt

    check_targets(name, out_dir, fmt)
    fig = make(name, **kw)
    try:
        path, sidecar = save(fig, Path(out_dir) / f"{name}.{fmt}", fmt)
    except OSError as exc:  # the folder changed while the figure rendered (checked before)
        raise FigureOutputError(f"-o: {out_dir} cannot be written ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)
    return path, sidecar, fig
