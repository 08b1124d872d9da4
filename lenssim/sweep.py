"""Parameter sweeps: renders of one scene over a grid of key values, sharing one compiled kernel.

``lenssim sweep scene.yaml --set camera.f_number=1.4,2,2.8,4`` (or :func:`run` from Python) renders
every step of the grid that its ``--set`` values span (several keys: their product, the first key
outermost) and writes ``renders/<name>-sweep/``: a folder per step with the usual outputs
(:func:`lenssim.io.outputs.write_outputs`), ``index.json`` (each step's parameters, its figures
from ``meta.json`` and the kernels it compiled) and ``sheet.png``, a labelled contact sheet.

One loaded Mitsuba scene serves all the steps (:class:`lenssim.rendering.renderer.SceneReuse`):
between steps only the values that changed are set through ``mi.traverse``; the camera's
continuous parameters are opaque drjit scalars (``lenssim/camera/plugin.py``), so a new f-number,
focus distance or light value reuses the compiled kernel. A key that changes the structure
(resolution, model, number of blades or stops, integrator, object count, ...) loads the scene
again: ``docs/sweeps.md`` lists them.

Values of a ``--set``: ``1.4,2,2.8`` (a list, each item YAML; commas inside brackets belong to the
item, so ``[1,0,0],[0,1,0]`` is two values), ``0.5:4:8`` (8 values from 0.5 to 4, linear),
``log:1.4:16:7`` (7 values, geometric). A single value is a fixed override of every step.

Steps run in this process, in ``jobs`` worker processes, or on a Dask cluster (``dask``: the
address of its scheduler); every way gives bit-identical images (the seeds are the scene's).
"""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import os
import re
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lenssim.scene.loader import LoadedScene, SceneError, _at_set

__all__ = ["MAX_STEPS", "Axis", "SweepResult", "SweepStep", "parse_axis", "run"]

#: The most steps one sweep may have (a grid beyond is almost certainly a typing mistake).
MAX_STEPS = 10_000
#: The most values one range (``a:b:n``) may give.
MAX_RANGE_VALUES = MAX_STEPS
#: Width of a contact-sheet cell, pixels (images are shrunk to it, never enlarged).
SHEET_CELL_PX = 256
_LABEL_PX = 14

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_RANGE_RE = re.compile(rf"^(?P<log>log:)?(?P<a>{_NUMBER}):(?P<b>{_NUMBER}):(?P<n>[^:]+)$")


@dataclass
class Axis:
    """One swept key: its values as YAML text (what ``--set`` gets) and as parsed values."""

    key: str
    texts: list[str]
    values: list[Any]
    spec: str = ""


def _split_items(raw: str) -> list[str]:
    """Split at commas outside brackets and quotes: ``[1,0],[0,1]`` → ``["[1,0]", "[0,1]"]``."""
    items, depth, quote, cur = [], 0, "", ""
    for ch in raw:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(cur.strip())
            cur = ""
            continue
        cur += ch
    items.append(cur.strip())
    return items


def _format(x: float) -> str:
    return repr(float(x))


def parse_axis(spec: str, file: str = "<sweep>") -> Axis:
    """Parse one ``--set key=values`` of a sweep (see the module docstring).

    Raises
    ------
    SceneError
        ``FILE:--set SPEC: key: message`` for a malformed spec or range.

    Examples
    --------
    >>> parse_axis("camera.f_number=2,4").values
    [2, 4]
    >>> parse_axis("camera.focus_distance_m=1:2:3").texts
    ['1.0', '1.5', '2.0']
    >>> [round(v, 3) for v in parse_axis("camera.f_number=log:2:8:3").values]
    [2.0, 4.0, 8.0]
    """
    from lenssim.scene.yaml_reader import YamlProblem, read_yaml

    where = _at_set(spec)
    if "=" not in spec:
        raise SceneError(file, where, spec or "(--set)", "expected key.path=value")
    key, _, raw = spec.partition("=")
    key = key.strip()
    raw = raw.strip()
    m = _RANGE_RE.match(raw)
    if m:
        a, b = float(m["a"]), float(m["b"])
        try:
            n = int(m["n"])
        except ValueError:
            n = 0
        kind = "log:START:STOP:COUNT" if m["log"] else "START:STOP:COUNT"
        if n < 2 or n > MAX_RANGE_VALUES:
            raise SceneError(
                file,
                where,
                key,
                f"got COUNT {m['n']!r} in {raw!r}; expected {kind} with 2 <= COUNT <= {MAX_RANGE_VALUES}",
            )
        if not a < b:
            raise SceneError(
                file, where, key, f"got {raw!r}; expected {kind} with START < STOP (list values to go down)"
            )
        if m["log"]:
            if not a > 0:
                raise SceneError(
                    file, where, key, f"got {raw!r}; expected log:START:STOP:COUNT with 0 < START"
                )
            values = [a * (b / a) ** (i / (n - 1)) for i in range(n)]
            values[-1] = b
        else:
            values = [a + (b - a) * i / (n - 1) for i in range(n)]
            values[-1] = b
        return Axis(key, [_format(v) for v in values], values, spec)
    texts = _split_items(raw)
    values = []
    for text in texts:
        if not text:
            raise SceneError(
                file, where, key, f"got an empty value in {raw!r}; expected values joined by commas"
            )
        try:
            value, _ = read_yaml(text)
        except YamlProblem as exc:
            raise SceneError(file, where, key, f"value {text!r} is not valid YAML ({exc.message})") from None
        values.append(value)
    return Axis(key, texts, values, spec)


def _axes(axes: Mapping[str, Any] | Sequence[str], file: str) -> list[Axis]:
    if isinstance(axes, Mapping):
        out = []
        for key, values in axes.items():
            if isinstance(values, str):
                out.append(parse_axis(f"{key}={values}", file))
            else:
                values = list(values) if isinstance(values, Sequence | np.ndarray) else [values]
                values = [v.item() if isinstance(v, np.generic) else v for v in values]
                out.append(Axis(key, [json.dumps(v) for v in values], values, f"{key}=..."))
        return out
    return [parse_axis(spec, file) for spec in axes]


@dataclass
class SweepStep:
    """One rendered step: its name (its folder), its parameters and its render."""

    name: str
    params: dict[str, Any]
    overrides: list[str]
    result: Any
    """The step's :class:`lenssim.rendering.renderer.RenderResult`."""
    loaded: LoadedScene | None = None
    kernels: dict = field(default_factory=dict)
    """JIT kernels the step launched and compiled (``dr.kernel_history()``)."""
    seconds: float = 0.0
    scene_loaded: bool = True
    """Whether the Mitsuba scene was loaded for this step (False: updated in place)."""


class _UNSET:
    """Not computed yet (a class, so that it pickles as itself)."""


@dataclass
class SweepResult:
    """The steps of a sweep, in grid order (the first key outermost).

    The shared preview exposure, the index and the contact sheet are computed from the steps when
    first read (or when the folder is written), not by :func:`run` itself: a sweep that is not
    written renders its steps and nothing else (``docs/sweeps.md``). Setting ``png_scale``
    recomputes the index and the sheet when next read; the steps are not to be changed after
    :func:`run` (what was derived from them is kept)."""

    steps: list[SweepStep]
    axes: list[Axis]
    out_dir: Path | None = None
    source: str = "<sweep>"
    """The scene file as given (``index.json → source``)."""
    fixed: list[str] = field(default_factory=list)
    """The overrides of every step (``index.json → fixed_overrides``)."""
    png_exposure: str | float = "shared"
    """``"shared"``, ``"auto"`` or the scale itself (:func:`run`)."""
    # caches of what is derived from the steps: no part of ``==`` or ``repr``
    _png_scale: Any = field(default=_UNSET, repr=False, compare=False)
    _index: Any = field(default=_UNSET, repr=False, compare=False)
    _sheet: Any = field(default=_UNSET, repr=False, compare=False)

    @property
    def results(self) -> list:
        """The steps' RenderResults."""
        return [s.result for s in self.steps]

    @property
    def compiled_kernels(self) -> int:
        return sum(s.kernels.get("compiled", 0) for s in self.steps)

    @property
    def png_scale(self) -> float | None:
        """The shared preview exposure factor (``png_exposure="shared"`` or a number); None for
        ``"auto"`` (each step exposed by itself)."""
        if self._png_scale is _UNSET:
            mode = self.png_exposure
            scale = None if mode == "auto" else mode
            self._png_scale = _shared_scale(self.steps) if mode == "shared" else scale
        return self._png_scale

    @png_scale.setter
    def png_scale(self, value) -> None:
        self._png_scale = value
        self._index = self._sheet = _UNSET  # both show the exposure

    @property
    def index(self) -> dict:
        """What ``index.json`` holds (:func:`index_record`)."""
        if self._index is _UNSET:
            self._index = index_record(self, self.source, self.fixed)
        return self._index

    @index.setter
    def index(self, value: dict) -> None:
        self._index = value

    @property
    def sheet(self) -> np.ndarray:
        """The contact sheet (H×W×3 uint8, :func:`contact_sheet`)."""
        if self._sheet is _UNSET:
            self._sheet = contact_sheet(self.steps, self.png_scale)
        return self._sheet

    @sheet.setter
    def sheet(self, value: np.ndarray) -> None:
        self._sheet = value


def _step_name(i: int, n: int) -> str:
    return f"{i:0{max(3, len(str(n - 1)))}d}"


def _scene_arg(scene, overrides: Sequence[str]):
    """What a worker needs to load a step: a path, or the scene's data (picklable)."""
    from lenssim import api

    if isinstance(scene, str | os.PathLike):
        from lenssim.scene.loader import read_scene_file

        # the path as the user gave it (messages name it so, as `lenssim render` does), the folder
        # it is relative to, for a worker whose working directory differs (Dask), and the file's
        # one read: every step, on every worker, is built from it (an edit of the file while the
        # sweep runs reaches no step)
        path = os.fspath(scene)
        return ("path", path, list(overrides), os.getcwd(), read_scene_file(path))
    loaded = api._loaded(scene, list(overrides), "sweep")
    return ("data", api._raw(loaded), loaded.source, str(loaded.base_dir), loaded.name)


@contextlib.contextmanager
def _as_given(arg):
    """Scene errors raised inside name the scene file (and the files beside it) as the user gave
    them, not through the absolute path a worker in another working directory loads."""
    try:
        yield
    except SceneError as exc:
        if arg[0] != "path" or Path(arg[1]).is_absolute():
            raise
        absolute = os.path.join(arg[3], arg[1])
        folder = os.path.dirname(absolute) + os.sep
        file = exc.file
        if file == absolute:
            file = arg[1]
        elif file.startswith(folder):
            file = os.path.join(os.path.dirname(arg[1]), file[len(folder) :])
        if file == exc.file:
            raise
        raise SceneError(file, exc.line, exc.key, exc.message) from None


def _load(arg, step_overrides: list[str]) -> LoadedScene:
    from lenssim.scene import loader

    if arg[0] == "path":
        _, path, overrides, cwd, parsed = arg
        # realpath, not samefile: the submitter's folder need not exist on a Dask worker
        if Path(path).is_absolute() or os.path.realpath(os.getcwd()) == os.path.realpath(cwd):
            return loader.scene_from_read(parsed, path, [*overrides, *step_overrides])
        if not os.path.isdir(cwd):
            raise SceneError(
                path,
                1,
                "(file)",
                f"the folder the sweep was submitted from, {cwd}, does not exist on this worker; "
                "expected the scene files at the same path on every Dask worker (or pass the "
                "scene's data, not its path)",
            )
        # another working directory: load through the absolute path, report the path as given
        with _as_given(arg):
            return loader.scene_from_read(parsed, os.path.join(cwd, path), [*overrides, *step_overrides])
    _, data, source, base_dir, name = arg
    import copy

    return loader.scene_from_data(
        copy.deepcopy(data), source=source, base_dir=base_dir, overrides=step_overrides, name=name
    )


_WORKER_REUSE = None


def render_steps(arg, steps: list, variant: str | None = None, reuse=None) -> list[tuple]:
    """Render steps (their override lists) one after another on one kept Mitsuba scene.

    Runs in this process, a worker process or a Dask worker; returns per step (result, kernels,
    seconds, whether the scene was loaded). Module-level, so that it pickles by name; a worker
    keeps its scene between calls (``reuse`` None), a sweep in this process brings its own."""
    global _WORKER_REUSE
    from lenssim.rendering import renderer

    if reuse is None:
        if _WORKER_REUSE is None:
            _WORKER_REUSE = renderer.SceneReuse()
        reuse = _WORKER_REUSE
        # a worker's warnings reach the terminal as the command's own do: one `lenssim: ...` line
        with warnings.catch_warnings():
            from lenssim.cli import warning_line

            warnings.formatwarning = warning_line
            return render_steps(arg, steps, variant, reuse)
    out = []
    for step in steps:  # override lists, or (in this process) the loaded scenes themselves
        loaded = step if isinstance(step, LoadedScene) else _load(arg, step)
        renderer.count_kernels(start=True)
        loads = reuse.loads
        t0 = time.perf_counter()
        # each step's warnings once per step, as from its own render: a new catch_warnings
        # block resets Python's once-per-location record (a clipping warning of the same text
        # at every step was printed for the first step only)
        with warnings.catch_warnings(), _as_given(arg):  # _as_given: a problem only the render
            result = renderer.render(loaded, variant=variant, reuse=reuse)  # reveals (gray_world)
        seconds = time.perf_counter() - t0
        out.append((result, renderer.count_kernels(), seconds, reuse.loads > loads))
    return out


def _chunks(items: list, n: int) -> list[list]:
    """``n`` contiguous chunks (neighbouring steps share a kept scene best)."""
    n = max(1, min(n, len(items)))
    size, extra = divmod(len(items), n)
    out, start = [], 0
    for i in range(n):
        end = start + size + (1 if i < extra else 0)
        out.append(items[start:end])
        start = end
    return out


def _run_steps(arg, overrides: list[list[str]], variant, jobs: int, dask: str | Any | None, loaded=None):
    """Yield ``(index, (result, kernels, seconds, loaded))`` per step as the steps finish."""
    if dask is not None:
        from lenssim.tiles import dask_client

        client, close = dask_client(dask)
        try:
            chunks = _chunks(list(range(len(overrides))), len(overrides))
            futures = {
                client.submit(render_steps, arg, [overrides[i] for i in c], variant, pure=False): c
                for c in chunks
            }
            for future, c in futures.items():  # in order: a step is reported when it is back
                yield from zip(c, future.result(), strict=True)
        finally:
            close()
        return
    if jobs > 1:
        from concurrent.futures import as_completed

        from lenssim.tiles import worker_pool  # spawned workers that die with this process

        chunks = _chunks(list(range(len(overrides))), jobs)
        with worker_pool(len(chunks)) as pool:
            futures = {pool.submit(render_steps, arg, [overrides[i] for i in c], variant): c for c in chunks}
            for future in as_completed(futures):
                yield from zip(futures[future], future.result(), strict=True)
        return
    from lenssim.rendering.renderer import SceneReuse

    reuse = SceneReuse()
    for i, o in enumerate(overrides):
        yield i, render_steps(arg, [o if loaded is None else loaded[i]], variant, reuse)[0]


def run(
    scene,
    axes: Mapping[str, Any] | Sequence[str],
    out_dir: str | Path | None = None,
    *,
    overrides: Sequence[str] = (),
    png_exposure: str | float = "shared",
    variant: str | None = None,
    jobs: int = 1,
    dask: str | Any | None = None,
    write: bool | None = None,
    progress: Callable[[int, int, SweepStep], None] | None = None,
) -> SweepResult:
    """Render a scene over a grid of key values.

    Parameters
    ----------
    scene
        A scene file path, a :class:`LoadedScene` or a mapping (as :func:`lenssim.render`).
    axes
        ``{"camera.f_number": [1.4, 2, 2.8]}`` (values, or a string such as ``"0.5:4:8"``), or
        ``--set`` strings (``["camera.f_number=1.4,2,2.8"]``). Several keys make a grid. The
        strings may include ``--unset KEY`` entries (:data:`lenssim.scene.loader.UNSET_PREFIX`,
        as the ``lenssim sweep`` command passes them): every step applies the fixed values, its
        axis values and the removals in the order given, as ``lenssim render`` applies its
        ``--set`` and ``--unset``.
    out_dir
        Where to write the sweep folder; ``None`` with ``write=True`` writes
        ``renders/<name>-sweep/``; with neither, nothing is written.
    overrides
        Fixed ``key=value`` overrides of every step, applied before ``axes``.
    png_exposure
        ``"shared"`` (one preview exposure for all steps: the 99th-percentile luminance over the
        whole sweep, so that exposure differences stay visible), ``"auto"`` (per image, as a single
        render) or a number (the scale itself).
    jobs, dask
        Worker processes, or a Dask scheduler address (or a ``distributed.Client``).

    Returns
    -------
    SweepResult
        With the per-step RenderResults (``result.results``), the index and the contact sheet.
    """
    from lenssim.scene.loader import UNSET_PREFIX

    file = str(scene) if isinstance(scene, str | os.PathLike) else getattr(scene, "source", "<dict>")
    # --set and --unset in command-line order: each step applies them in that order, an axis's
    # value where its --set was given, as `lenssim render` with the step's values would.
    given = [] if isinstance(axes, Mapping) else list(axes)
    unsets = {i: o for i, o in enumerate(given) if isinstance(o, str) and o.startswith(UNSET_PREFIX)}
    parsed = _axes(
        axes if isinstance(axes, Mapping) else [o for o in given if o not in unsets.values()], file
    )
    order: list[Axis | str] = list(parsed)
    for i in sorted(unsets):
        order.insert(i, unsets[i])
    seen: set[str] = set()
    for a in parsed:  # a key given twice would silently replace the first axis
        if a.key in seen:
            raise SceneError(file, _at_set(a.spec), a.key, "given twice; give one --set per key")
        seen.add(a.key)
    fixed = [a for a in parsed if len(a.values) == 1]
    swept = [a for a in parsed if len(a.values) > 1] or parsed[:1]
    n = math.prod(len(a.values) for a in swept) if swept else 1
    if n > MAX_STEPS:
        spec = swept[-1].spec
        raise SceneError(
            file,
            _at_set(spec),
            swept[-1].key,
            f"the grid has {n} steps ({' x '.join(str(len(a.values)) for a in swept)}); "
            f"expected at most {MAX_STEPS}",
        )
    scale_fixed = _png_mode(png_exposure, file)
    fixed_ids = {id(a) for a in fixed}
    base = [
        *overrides,
        *(
            o if isinstance(o, str) else f"{o.key}={o.texts[0]}"
            for o in order
            if isinstance(o, str) or id(o) in fixed_ids
        ),
    ]
    combos = list(itertools.product(*(range(len(a.values)) for a in swept)))
    step_overrides = [
        [f"{a.key}={a.texts[i]}" for a, i in zip(swept, combo, strict=True)] for combo in combos
    ]

    def in_order(combo) -> list[str]:
        """The step's fixed and swept overrides in the order they were given."""
        text = {id(a): a.texts[i] for a, i in zip(swept, combo, strict=True)}
        text.update((id(a), a.texts[0]) for a in fixed)
        return [o if isinstance(o, str) else f"{o.key}={text[id(o)]}" for o in order]

    ordered = [in_order(combo) for combo in combos]
    arg = _scene_arg(scene, list(overrides))
    # Every step's scene is validated before anything renders: a bad value stops the sweep at once.
    loaded_steps = [_load(arg, o) for o in ordered]
    target = None
    if out_dir is not None or write:
        from lenssim.io.atomic import probe_output_dir

        name = loaded_steps[0].name
        target = Path(out_dir) if out_dir is not None else Path("renders") / f"{name}-sweep"
        probe_output_dir(target)  # refused before rendering (OutputDirError, one line)
    from lenssim.scene.checks import non_finite_render_problem

    steps: list[SweepStep | None] = [None] * n
    for done, (i, (result, kernels, seconds, fresh)) in enumerate(
        _run_steps(arg, ordered, variant, int(jobs), dask, loaded_steps)
    ):
        params = {a.key: a.values[j] for a, j in zip(swept, combos[i], strict=True)}
        problem = non_finite_render_problem(result, loaded_steps[i])
        if problem is not None:  # NaN/inf pixels: the step's scene, not the sweep folder (-o)
            step_set = " ".join(f"--set {o}" for o in step_overrides[i])
            message = f"step {_step_name(i, n)} ({step_set}): {problem.message}"
            raise SceneError(problem.file, problem.line, problem.key, message)
        step = SweepStep(
            _step_name(i, n), params, step_overrides[i], result, loaded_steps[i], kernels, seconds, fresh
        )
        steps[i] = step
        if progress is not None:
            progress(done, n, step)
    out = SweepResult(steps, swept, source=file, fixed=base, png_exposure=scale_fixed)
    if target is not None:
        out.out_dir = write_sweep(out, target)
    return out


def _png_mode(png_exposure, file: str):
    if png_exposure in ("shared", "auto"):
        return png_exposure
    try:
        scale = float(png_exposure)
    except (TypeError, ValueError):
        scale = float("nan")
    if not (math.isfinite(scale) and scale > 0):
        raise SceneError(
            file, 1, "--png-exposure", f"got {png_exposure!r}; expected auto, shared or a positive number"
        )
    return scale


def _shared_scale(steps: list[SweepStep]) -> float | None:
    """One preview scale for every step: the preview rule over all the steps' pixels at once."""
    from lenssim.io.png import preview_scale

    images = [s.result.image for s in steps if getattr(s.result, "sensor", None) is None]
    if not images:
        return None
    return preview_scale(np.concatenate([im.reshape(-1, 1, 3) for im in images], axis=0))


def _preview(step: SweepStep, scale) -> np.ndarray:
    from lenssim.io.png import to_srgb8

    sensor = getattr(step.result, "sensor", None)
    if sensor is not None:
        return sensor.srgb8
    return to_srgb8(step.result.image, None if scale == "auto" else scale)


def _label(params: dict) -> str:
    def short(v):
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    return "  ".join(f"{k.split('.')[-1]}={short(v)}" for k, v in params.items())


def contact_sheet(steps: list[SweepStep], scale) -> np.ndarray:
    """The steps' previews in a grid (a row per value of the outer key), each labelled."""
    from PIL import Image, ImageDraw

    n = len(steps)
    cols = min(n, 8) if n else 1
    rows = -(-n // cols)
    first = _preview(steps[0], scale)
    h0, w0 = first.shape[:2]
    w = min(SHEET_CELL_PX, w0)
    h = max(1, round(h0 * w / w0))
    sheet = Image.new("RGB", (cols * w, rows * (h + _LABEL_PX)), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for i, step in enumerate(steps):
        img = Image.fromarray(_preview(step, scale) if i else first)
        if img.size != (w, h):
            img = img.resize((w, h), Image.Resampling.BOX)
        x, y = (i % cols) * w, (i // cols) * (h + _LABEL_PX)
        sheet.paste(img, (x, y))
        draw.text((x + 2, y + h + 1), _label(step.params), fill=(0, 0, 0))
    return np.asarray(sheet)


def _figures(meta: dict) -> dict:
    keys = ("f_number", "focus_distance_m", "focal_length_mm", "aperture_diameter_mm", "fov_deg")
    out = {k: meta[k] for k in keys if k in meta}
    out["png_exposure_scale"] = meta.get("png_exposure", {}).get("scale")
    return out


def index_record(result: SweepResult, source: str, fixed: list[str]) -> dict:
    """``index.json``: the axes, then per step its folder, parameters, figures and kernels."""
    from lenssim.io.outputs import output_record

    steps = []
    for s in result.steps:
        meta = output_record(s.result, s.loaded, png_scale=_step_scale(s, result.png_scale))
        steps.append(
            {
                "name": s.name,
                "params": s.params,
                "overrides": s.overrides,
                "figures": _figures(meta),
                "seconds": s.seconds,
                "scene_loaded": s.scene_loaded,
                "kernels": {k: v for k, v in s.kernels.items() if k != "hashes"},
            }
        )
    return {
        "lenssim_sweep": 1,
        "source": source,
        "fixed_overrides": fixed,
        "axes": [{"key": a.key, "values": a.values} for a in result.axes],
        "png_exposure": {"mode": "auto" if result.png_scale is None else "shared", "scale": result.png_scale},
        "compiles": _compiles(result.steps),
        "steps": steps,
    }


def _compiles(steps: list[SweepStep]) -> dict:
    """Kernels per sweep: ``new_kernels_per_step`` counts kernels (by hash) no earlier step of the
    sweep launched, i.e. what a cold cache would compile; ``compiled`` what was compiled here
    (drjit's disk cache may hold kernels from an earlier run)."""
    seen: set[str] = set()
    new = []
    for s in steps:
        hashes = set(s.kernels.get("hashes", ()))
        new.append(len(hashes - seen))
        seen |= hashes
    return {
        "distinct_kernels": len(seen),
        "new_kernels_per_step": new,
        "compiled": sum(s.kernels.get("compiled", 0) for s in steps),
        "compiled_per_step": [s.kernels.get("compiled", 0) for s in steps],
        "launched": sum(s.kernels.get("launched", 0) for s in steps),
        "scene_loads": sum(1 for s in steps if s.scene_loaded),
    }


def _step_scale(step: SweepStep, scale):
    return None if getattr(step.result, "sensor", None) is not None else scale


def write_sweep(result: SweepResult, out_dir: str | Path) -> Path:
    """Write the sweep folder atomically: the step folders, ``index.json`` and ``sheet.png``.

    The folder is one output (:func:`lenssim.io.atomic.atomic_output_dir`): its marker lists its
    files and its step folders, each a complete render output with its own marker, so a later
    sweep may replace it and nothing else is ever deleted (``docs/outputs.md``)."""
    from PIL import Image

    from lenssim.io.atomic import atomic_output_dir, atomic_write_text
    from lenssim.io.outputs import write_outputs

    out = Path(out_dir)
    with atomic_output_dir(out) as tmp:
        for s in result.steps:
            write_outputs(s.result, s.loaded, tmp / s.name, png_scale=_step_scale(s, result.png_scale))
        atomic_write_text(tmp / "index.json", json.dumps(_jsonable(result.index), indent=2) + "\n")
        Image.fromarray(result.sheet).save(tmp / "sheet.png", compress_level=1)
    return out


def _jsonable(x):
    from lenssim.io import to_jsonable

    return to_jsonable(x)
