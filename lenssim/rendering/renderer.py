"""Rendering a validated scene: variant, passes, seeds and timing.

A drjit array holds fewer than 2³² entries and Mitsuba renders one wavefront of W·H·spp samples,
so the samples are split into passes of at most ``render.max_samples_per_pass`` samples each; the
passes are averaged with weights equal to their spp (exact for a box filter, whose per-pass pixel
value is the mean of that pass's samples). Memory therefore stays bounded whatever the spp.

Time (``lenssim/camera/motion.py``). Camera motion needs nothing here: the plugin moves each ray
with its own time. Moving objects are rendered in ``n`` time slices of the frame [0, t_end]: the
scene is loaded once; before slice k the moving shapes are set to their pose at the slice's middle
through ``mi.traverse`` (a sphere's, rectangle's or disk's ``to_world``; a mesh's or cube's vertex
positions and normals) and the plugin is told the slice's bounds, so its rays take their times
inside the slice with the weight overlap/T. Each slice renders every pass at the scene's spp and
the slices' images are summed: their weights add up to one for every row, so the sum is the full
time integral. Rows and slices under a rolling shutter: row v is exposed in exactly the slices
that overlap [t_v, t_v + T] (t_v = v·readout/H), a contiguous band of rows per slice. The film is
cut to the tallest such band once (kept at the film's top: Mitsuba compiles a film block's offset
into its kernels) and, per slice, the camera moves the band's rays to the slice's first row (an
opaque offset); the band's image is added at those rows, and a slice that exposes no row is
skipped. So a slice traces only rays whose times fall inside it, up to the band's few extra rows
(weight 0). The slice bounds and row offset are opaque drjit scalars and the shapes' parameters
are data, so the slices reuse the compiled kernels (``benchmarks/bench_motion.py`` counts them).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import numpy as np

from lenssim.rendering.variant import configure_libllvm, load_dict, load_file, resolve_variant

configure_libllvm()  # before drjit is imported anywhere below

import drjit as dr  # noqa: E402
import mitsuba as mi  # noqa: E402

from lenssim.camera import motion, plugin  # noqa: E402
from lenssim.camera.geometry import CameraGeometry  # noqa: E402
from lenssim.rendering import rows as rows_mod  # noqa: E402
from lenssim.scene import to_mitsuba  # noqa: E402
from lenssim.scene.loader import LoadedScene, SceneError  # noqa: E402

#: The most samples per pixel a render takes after the sampler's rounding (render.spp's limit).
MAX_RENDERED_SPP = 2**24


class SppRoundingError(SceneError):
    """render.spp that the sampler rounds above :data:`MAX_RENDERED_SPP`, or that cannot be split
    into passes the sampler keeps within ``render.max_samples_per_pass``; one line, located at
    render.spp's line or ``--set`` (:meth:`LoadedScene.error`)."""


@dataclass
class RenderResult:
    """A rendered sensor image and what made it."""

    image: np.ndarray
    """H×W×3 float32, linear: irradiance in W/m² (or radiance, per the camera's radiometry)."""
    geometry: CameraGeometry
    variant: str
    spp: int
    seed: int
    passes: list[int]
    render_seconds: float
    spectral_film: bool = False
    """True when the film's channels are the camera's spectral sensitivities (specfilm)."""
    sensor: object | None = None
    """The sensor chain's :class:`lenssim.pipeline.chain.SensorResult` (scenes with a pipeline)."""
    pipeline_seconds: float = 0.0
    time: motion.TimePlan | None = None
    """The frame's shutter, motion and time slices (None for the cross-check sensors)."""
    aovs: dict | None = None
    """``render.aovs``: the ``aovs.exr`` channels by name (:mod:`lenssim.rendering.aovs`)."""
    spp_rendered: int | None = None
    """Samples per pixel taken: ``spp`` as the sampler rounded it (:func:`rendered_spp`)."""
    tiles: dict | None = None
    """How a tiled render was made (:func:`lenssim.tiles.render_tiled`): ``bands``,
    ``exact_rows`` and ``reason``; None for an untiled render."""


#: Set (to "1") by ``lenssim -q``: Mitsuba's log lines are dropped (the environment reaches the
#: ``--jobs`` workers too).
QUIET_ENV = "LENSSIM_QUIET"


class _PlainAppender(mi.Appender):
    """Mitsuba's log as lenssim prints it: one plain line on stderr per message (no ANSI colours,
    no date), nothing under ``-q``. Errors are not printed: Mitsuba raises them as exceptions,
    which lenssim reports (or lets through) as errors."""

    def append(self, level, text):
        import os
        import sys

        if level >= mi.LogLevel.Error or os.environ.get(QUIET_ENV) == "1":
            return
        line = f"lenssim: mitsuba: {' '.join(str(text).split())}"
        if line in _seen_lines:  # a sampler warns at load and again at every mi.render
            return
        _seen_lines.add(line)
        print(line, file=sys.stderr, flush=True)

    def log_progress(self, *args, **kwargs):
        pass


_log_routed = False
_seen_lines: set[str] = set()


def route_mitsuba_log() -> None:
    """Replace Mitsuba's coloured stream appender by :class:`_PlainAppender` (once per process)."""
    global _log_routed
    if _log_routed:
        return
    logger = mi.logger() if hasattr(mi, "logger") else mi.Thread.thread().logger()
    formatter = logger.formatter()
    formatter.set_has_date(False)
    formatter.set_has_thread(False)
    logger.clear_appenders()
    logger.add_appender(_PlainAppender())
    _log_routed = True


def set_variant(name: str) -> None:
    """``mi.set_variant`` and (re-)register the lenssim camera for that variant."""
    route_mitsuba_log()
    if mi.variant() != name:
        mi.set_variant(name)
    plugin.register()


#: Samplers whose ``sample_count()`` is the count they were given, for every count: nothing to
#: probe (Mitsuba 3.9's ``independent`` stores ``sample_count`` as given;
#: ``tests/test_startup.py`` checks it against Mitsuba's own answer).
KEEPS_EVERY_COUNT = frozenset({"independent"})


@functools.cache
def _quiet_sample_count(sampler: str, n: int) -> int:
    """``sample_count()`` of ``sampler`` loaded with ``n`` samples, Mitsuba's log silenced (a
    rounding sampler warns at load; the render warns once itself). Cached: the rounding depends
    on the sampler type and ``n`` only, and pass planning asks for the same counts again (its
    binary search, every render of a sweep). A sampler of :data:`KEEPS_EVERY_COUNT` is not
    loaded: its count is ``n``."""
    if sampler in KEEPS_EVERY_COUNT:
        return int(n)
    logger = mi.logger() if hasattr(mi, "logger") else mi.Thread.thread().logger()
    level = logger.log_level()
    logger.set_log_level(mi.LogLevel.Error)
    try:
        return int(mi.load_dict({"type": sampler, "sample_count": int(n)}).sample_count())
    finally:
        logger.set_log_level(level)


def rendered_spp(sampler: str, passes: list[int]) -> int:
    """Samples per pixel Mitsuba takes for ``passes`` with ``sampler``: each pass's count as the
    sampler rounds it (``sample_count()`` after loading; in Mitsuba 3.9 ldsampler rounds up to a
    power of 4, stratified to a square, multijitter to ``a·b`` with ``a = ⌊√n⌋``,
    ``b = ⌈n/a⌉``, orthogonal to a prime's square), summed (a variant must be set).

    ``rendered_spp("independent", [3, 3])`` is 6; ``rendered_spp("ldsampler", [3])`` is 4
    (``tests/rendering/test_spp_rendered.py``).
    """
    counts = {}
    for n in set(passes):
        counts[n] = _quiet_sample_count(sampler, n)
    return sum(counts[n] for n in passes)


def _largest_kept(sampler: str, limit: int) -> int:
    """The largest count ``c <= limit`` that ``sampler`` keeps (``sample_count(c) == c``), 0 if none.

    Mitsuba rounds up monotonically, so this is ``sample_count(x)`` for the largest ``x`` whose
    rounding stays within ``limit`` (binary search)."""
    lo, hi = 0, int(limit)  # sample_count(lo) <= limit holds for lo (0: nothing yet)
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if _quiet_sample_count(sampler, mid) <= limit:
            lo = mid
        else:
            hi = mid - 1
    return _quiet_sample_count(sampler, lo) if lo else 0


def _kept_counts(sampler: str, cap: int) -> list[int]:
    """Every count ``<= cap`` that ``sampler`` keeps, largest first."""
    out, c = [], _largest_kept(sampler, cap)
    while c:
        out.append(c)
        c = _largest_kept(sampler, c - 1)
    return out


def _sum_of(rest: int, counts: list[int]) -> list[int] | None:
    """``rest`` as a sum of ``counts`` (largest first), greedy first, then depth-first with the
    sums already found impossible remembered; None if there is none."""
    failed: set[int] = set()
    stack, path = [(rest, 0)], []
    while stack:
        r, i = stack[-1]
        if r == 0:
            return path
        while i < len(counts) and (counts[i] > r or r - counts[i] in failed):
            i += 1
        if i == len(counts):
            failed.add(r)
            stack.pop()
            if path:
                path.pop()
            continue
        stack[-1] = (r, i + 1)
        path.append(counts[i])
        stack.append((r - counts[i], 0))
    return None


def _kept_split(sampler: str, total: int, cap: int) -> list[int] | None:
    """``total`` as a sum of counts ``sampler`` keeps, each at most ``cap``: as many passes of the
    largest such count as leave a remainder that is itself such a sum; None if there is none."""
    counts = _kept_counts(sampler, min(cap, total))
    if not counts:
        return None
    big = counts[0]
    k_max = total // big
    for k in range(k_max, max(-1, k_max - 8), -1):
        rest = _sum_of(total - k * big, counts)
        if rest is not None:
            return [big] * k + rest
    return None


def plan_passes(
    width: int, height: int, spp: int, max_samples_per_pass: int, sampler: str = "independent"
) -> list[int]:
    """Split ``spp`` into passes of at most ``max_samples_per_pass`` samples each.

    For ``independent``: near-equal passes summing to ``spp``. For a sampler that rounds the
    count (ldsampler, stratified, multijitter, orthogonal): ``spp`` is rounded once to the
    sampler's count (``sample_count()``, the ``spp_rendered`` recorded), and when that does not
    fit one pass it is split into passes that are each a count the sampler keeps unchanged, so
    the samples taken are the rounded request and every pass is within the limit. Raises
    ``ValueError`` (one line) where no such split exists. A variant must be set for a rounding
    sampler.

    Examples
    --------
    >>> plan_passes(1024, 1024, 4096, 2**28)
    [256, 256, 256, 256, 256, 256, 256, 256, 256, 256, 256, 256, 256, 256, 256, 256]
    >>> plan_passes(64, 48, 100, 2**28)
    [100]
    """
    per_pass = max(1, max_samples_per_pass // (width * height))
    if sampler != "independent":
        total = _quiet_sample_count(sampler, spp)
        if total <= per_pass:
            return [int(spp)]  # one pass: Mitsuba takes the rounded count itself
        if total > MAX_RENDERED_SPP:
            return [int(spp)]  # refused by the caller (render.spp above the limit)
        split = _kept_split(sampler, total, per_pass)
        if split is None:
            raise ValueError(
                f"the {sampler} sampler rounds {spp} to {total} samples per pixel, which cannot be "
                f"split into passes of at most {per_pass} spp ({max_samples_per_pass} samples at "
                f"{width}x{height}) that it takes unchanged; raise render.max_samples_per_pass or "
                f"use the independent sampler"
            )
        return split
    n = -(-spp // per_pass)
    base, extra = divmod(spp, n)
    return [base + 1] * extra + [base] * (n - extra)


def _spp_error(loaded: LoadedScene, message: str) -> SppRoundingError:
    """:class:`SppRoundingError` at render.spp's line in the scene file, or its ``--set``."""
    e = loaded.error(("render", "spp"), message)
    return SppRoundingError(e.file, e.line, e.key, e.message)


def pass_seed(seed: int, index: int) -> int:
    """Sampler seed of pass ``index``: the scene's seed for pass 0, then a fixed hash."""
    if index == 0:
        return seed
    return (seed * 2654435761 + index * 40503 + 0x9E3779B9) % 2**32


def render_dict(
    scene_dict: dict,
    passes: list[int],
    seed: int,
    slices=None,
    reuse: SceneReuse | None = None,
    progress=None,
    band_rows: tuple[int, int] | None = None,
) -> np.ndarray:
    """Render a Mitsuba scene dictionary pass by pass; returns the spp-weighted mean image.

    ``band_rows`` (first_row, count) renders only those rows, bit for bit as the whole film renders
    them (:func:`lenssim.rendering.rows.render_rows`; a JIT variant, the independent sampler).

    ``slices`` (a :class:`TimeSlices`) renders the passes once per time slice and sums the slices.
    ``progress(done, total)`` is called after every pass (``total``: passes × time slices).
    ``reuse`` (a :class:`SceneReuse`) keeps the loaded scene from the previous call and changes
    only the values that differ (a sweep); a scene with time slices is always loaded afresh.
    """
    if reuse is not None and slices is None:
        scene = reuse.scene_for(scene_dict)
    else:
        scene = load_dict(scene_dict)
        if reuse is not None:
            reuse.forget()  # time slices move shapes and crop the film of this scene
    n_slices = 1 if slices is None else slices.count
    acc = None
    for k in range(n_slices):
        rows = slice(None)
        if slices is not None:
            rows = slices.enter(scene, k)
            if rows is None:  # no row's interval overlaps this slice
                continue
        for i, spp_i in enumerate(passes):
            seed_i = pass_seed(seed, k * len(passes) + i)
            if band_rows is None:
                img = mi.render(scene, spp=int(spp_i), seed=seed_i)
            else:
                base = rows_mod.dict_base_seed(scene_dict)  # Mitsuba shows it only as text
                img = rows_mod.render_rows(scene, int(spp_i), seed_i, *band_rows, base_seed=base)
            arr = np.array(img, dtype=np.float64)
            if acc is None:
                acc = np.zeros((slices.height if slices is not None else arr.shape[0], *arr.shape[1:]))
            acc[rows] += arr * spp_i
            del img
            dr.flush_malloc_cache()
            if progress is not None:
                progress(k * len(passes) + i + 1, n_slices * len(passes))
    return (acc / sum(passes)).astype(np.float32)


def render_mitsuba_file(path, variant: str, render_spp: int, seed: int, **params: str) -> np.ndarray:
    """Mitsuba's own render of an XML scene file (``mi.load_file`` + ``mi.render``), no lenssim camera.

    The independent reference for checks that compare lenssim with Mitsuba's built-in sensors;
    ``variant`` must be the variant already set (the one the lenssim render used), so that both
    renders share it. ``params`` are the file's ``$name`` substitutions.
    """
    if mi.variant() != variant:
        raise RuntimeError(f"Mitsuba's variant is {mi.variant()}, the lenssim render used {variant}")
    scene = load_file(path, **params)
    return np.array(mi.render(scene, spp=int(render_spp), seed=int(seed)), dtype=float)


def _leaves(d, prefix: str = "") -> dict | None:
    """A Mitsuba scene dictionary flattened to ``{"sensor.fx": value, ...}`` (None for values
    that cannot be compared, such as loaded Mitsuba objects)."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            sub = _leaves(v, key + ".")
            if sub is None:
                return None
            out.update(sub)
            out[key + ".__keys__"] = tuple(v)  # a key added or removed is structure
        elif isinstance(v, bool | int | float | str) or v is None:
            out[key] = v
        elif isinstance(v, list | tuple) and all(isinstance(x, int | float) for x in v):
            out[key] = tuple(v)
        elif isinstance(v, list | tuple):
            out[key] = repr(v)
        elif hasattr(v, "matrix"):  # a ScalarTransform4f
            out[key] = tuple(np.asarray(v.matrix, dtype=float).ravel().tolist())
        else:
            return None
    return out


class SceneReuse:
    """One loaded Mitsuba scene kept across renders whose dictionaries differ only in values.

    :meth:`scene_for` compares the new scene dictionary with the one the scene was loaded from.
    Where every differing entry is a parameter of ``mi.traverse`` (the camera's continuous
    parameters, ``lenssim/camera/plugin.py``; an emitter's or a material's value), the values are
    set and the scene and its compiled kernels are kept; anything else (a new type, resolution,
    sampler, object count, a changed transform, the variant) loads the scene again. ``loads`` and
    ``updates`` count what happened (``docs/sweeps.md``).
    """

    def __init__(self):
        self.scene = None
        self._leaves: dict | None = None
        self._variant = None
        self.loads = 0
        self.updates = 0

    def forget(self) -> None:
        self.scene, self._leaves = None, None

    def _changes(self, leaves: dict | None) -> tuple[dict, object] | None:
        """The traverse keys to set (and the scene's parameters), or None to load the scene again."""
        if self.scene is None or leaves is None or self._leaves is None or mi.variant() != self._variant:
            return None
        if leaves.keys() != self._leaves.keys():
            return None
        changed = {k: v for k, v in leaves.items() if v != self._leaves[k]}
        if not changed:
            return {}, None
        params = mi.traverse(self.scene)
        if not all(k in params and isinstance(v, int | float | tuple) for k, v in changed.items()):
            return None
        return changed, params

    def scene_for(self, scene_dict: dict):
        """The loaded scene for ``scene_dict``: the kept one with its values updated, or a new one."""
        leaves = _leaves(scene_dict)
        found = self._changes(leaves)
        changes, params = found if found is not None else (None, None)
        if changes is None:
            self.scene = load_dict(scene_dict)
            self._variant = mi.variant()
            self.loads += 1
        elif changes:
            try:
                for key, value in changes.items():
                    current = params[key]
                    params[key] = type(current)(*value) if isinstance(value, tuple) else value
                params.update()
            except (ValueError, TypeError):  # a value the plugin reads as structure
                self.scene = load_dict(scene_dict)
                self.loads += 1
            else:
                self.updates += 1
        self._leaves = leaves
        return self.scene


def count_kernels(start: bool = False) -> dict:
    """JIT kernels launched, compiled (not in drjit's in-memory or disk cache) and their hashes
    since the last call, from ``dr.kernel_history()``; ``start`` clears the history and turns the
    recording on."""
    history = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
    if start:
        dr.set_flag(dr.JitFlag.KernelHistory, True)
        return {"launched": 0, "compiled": 0}
    return {
        "launched": len(history),
        "compiled": sum(1 for k in history if not k.get("cache_hit")),
        "hashes": sorted({str(k["hash"]) for k in history}),
    }


class TimeSlices:
    """Moves a loaded Mitsuba scene's moving shapes to each slice and tells the camera its bounds."""

    def __init__(self, plan: motion.TimePlan, loaded: LoadedScene):
        self.plan = plan
        self.bounds = motion.slice_bounds(plan.shutter.frame_end_s, plan.time_slices)
        self.count = len(self.bounds)
        self._keys = {i: to_mitsuba.object_key(i, loaded.scene.objects[i]) for i in plan.objects}
        self._params = None
        self._start: dict = {}
        self.height = plan.shutter.height_px
        # A rolling shutter's slice exposes only the rows whose interval overlaps it: the film is
        # cropped to them, so a slice traces those rows only.
        self._rows = None
        if plan.shutter.readout_s > 0:
            starts = plan.shutter.row_start_s(np.arange(self.height))
            self._rows = []
            for a, b in self.bounds:
                hit = np.nonzero(motion.slice_weight(starts, plan.shutter.exposure_s, a, b) > 0)[0]
                self._rows.append((int(hit.min()), int(hit.max()) + 1) if hit.size else None)
            # One crop height for every slice (the film's block size is compiled in): the
            # tallest band, slid to stay inside the film; its extra rows carry weight 0.
            tall = max(r1 - r0 for r0, r1 in filter(None, self._rows))
            self._rows = [None if r is None else (min(r[0], self.height - tall), tall) for r in self._rows]

    def _prepare(self, scene) -> None:
        params = mi.traverse(scene)
        for i, key in self._keys.items():
            if f"{key}.vertex_positions" in params:
                pos = np.array(params[f"{key}.vertex_positions"], dtype=np.float64).reshape(-1, 3)
                nrm_key = f"{key}.vertex_normals"
                nrm = None
                if nrm_key in params and dr.width(params[nrm_key]) > 0:
                    nrm = np.array(params[nrm_key], dtype=np.float64).reshape(-1, 3)
                self._start[i] = ("mesh", pos, nrm)
            else:
                m = np.array(params[f"{key}.to_world"].matrix, dtype=np.float64).reshape(4, 4)
                self._start[i] = ("to_world", m, None)
        if self._rows is not None:
            # The film holds one band of rows at its top; the camera moves the band's rays.
            tall = next(r[1] for r in self._rows if r is not None)
            params["sensor.film.crop_size"] = [int(scene.sensors()[0].film().size()[0]), tall]
        self._params = params

    def enter(self, scene, k: int):
        """Put slice k in place: shapes at the slice's middle time, the camera's bounds and, for a
        rolling shutter, the film cropped to the rows it exposes. Returns those rows (a slice of
        the image), or None when no row is exposed during the slice."""
        if self._params is None:
            self._prepare(scene)
        rows = slice(None)
        if self._rows is not None:
            if self._rows[k] is None:
                return None
            r0, tall = self._rows[k]
            rows = slice(r0, r0 + tall)
        a, b = self.bounds[k]
        t_mid = 0.5 * (a + b)
        params = self._params
        for i, key in self._keys.items():
            m = self.plan.objects[i].world_from_start(t_mid)
            kind, start, nrm = self._start[i]
            if kind == "mesh":
                # The buffer's own type: mi.Float in a JIT variant, drjit.scalar.ArrayXf in a
                # scalar one (where mi.Float is a Python float and refuses an array).
                buf = type(params[f"{key}.vertex_positions"])
                params[f"{key}.vertex_positions"] = buf((start @ m[:3, :3].T + m[:3, 3]).ravel())
                if nrm is not None:
                    params[f"{key}.vertex_normals"] = buf((nrm @ m[:3, :3].T).ravel())
            else:
                params[f"{key}.to_world"] = mi.Transform4f((m @ start).tolist())
        params.update()
        scene.sensors()[0].set_time_slice(a, b, None if self._rows is None else rows.start)
        return rows


def bounding_points(scene_dict: dict, loaded: LoadedScene, indices) -> dict:
    """Corners of the Mitsuba bounding boxes of ``scene.objects[i]`` at t = 0, for each index."""
    if not indices:
        return {}
    keys = {to_mitsuba.object_key(i, loaded.scene.objects[i]) for i in indices}
    world = {k: v for k, v in scene_dict.items() if k in keys}
    shapes = {s.id(): s for s in load_dict({"type": "scene", **world}).shapes()}
    out = {}
    for i in indices:
        box = shapes[to_mitsuba.object_key(i, loaded.scene.objects[i])].bbox()
        lo, hi = np.array(box.min, dtype=float), np.array(box.max, dtype=float)
        out[i] = np.array([[(lo, hi)[b >> j & 1][j] for j in range(3)] for b in range(8)])
    return out


def apply_camera_diffraction(image: np.ndarray, geom: CameraGeometry, mode: str = "fraunhofer") -> np.ndarray:
    """Convolve a rendered irradiance image with the aperture's Fraunhofer PSF per channel.

    Shift-invariant (paraxial) approximation: one PSF for the whole field, at the image distance,
    at :data:`lenssim.optics.diffraction.RGB_WAVELENGTHS_NM` for R, G, B (spectral variants also
    write RGB films, so the same wavelengths apply).
    """
    from lenssim.optics.diffraction import (
        RGB_WAVELENGTHS_NM,
        convolve_image,
        diffract_image,
        psf_fresnel_pinhole,
    )

    if mode == "fresnel":
        # Far objects: the PSF of a plane wave through the hole, per channel's wavelength.
        psfs = [
            psf_fresnel_pinhole(
                geom.pixel_pitch_mm[0], geom.image_distance_mm, geom.aperture_diameter_mm, lam
            )
            for lam in RGB_WAVELENGTHS_NM
        ]
        cap = max(image.shape[:2]) // 2
        psfs = [p if p.shape[0] // 2 <= cap else _crop(p, cap) for p in psfs]
        return convolve_image(image.astype(np.float64), psfs).astype(np.float32)

    out = diffract_image(
        image.astype(np.float64), geom.aperture, geom.pixel_pitch_mm[0], geom.image_distance_mm
    )
    return out.astype(np.float32)


def _crop(kernel: np.ndarray, radius: int) -> np.ndarray:
    c = kernel.shape[0] // 2
    k = kernel[c - radius : c + radius + 1, c - radius : c + radius + 1]
    return k / k.sum()


def render(
    loaded: LoadedScene,
    variant: str | None = None,
    sensor: dict | None = None,
    reuse: SceneReuse | None = None,
    progress=None,
    band: tuple[int, int, int] | None = None,
) -> RenderResult:
    """Render a loaded scene through the lenssim camera (or ``sensor``, a Mitsuba sensor dict).

    Parameters
    ----------
    loaded : LoadedScene
        From :func:`lenssim.scene.loader.load_scene`.
    variant : str, optional
        Overrides ``render.variant``.
    sensor : dict, optional
        A Mitsuba sensor dictionary used instead of the lenssim camera (cross-checks).
    progress : callable, optional
        ``progress(done, total)`` after every pass (the command line draws it, ``lenssim/progress.py``).
    reuse : SceneReuse, optional
        Keeps the loaded Mitsuba scene between calls (sweeps, ``lenssim/sweep.py``).
    band : (first_row, rows, index), optional
        Render only this band of rows, bit for bit as the whole film renders them
        (:mod:`lenssim.rendering.rows`; where that cannot be done, a scalar variant or another
        sampler, through a film crop window with the band's seed, :func:`band_seed`), and no
        diffraction or sensor pipeline: one tile of
        :func:`lenssim.tiles.render_tiled`, which stitches the bands and calls :func:`finish`.
    """
    settings = loaded.scene.render
    name = resolve_variant(variant or settings.variant)
    set_variant(name)
    geom = loaded.geometry()
    w, h = geom.resolution
    try:
        passes = plan_passes(w, h, settings.spp, settings.max_samples_per_pass, settings.sampler)
    except ValueError as exc:
        raise _spp_error(loaded, f"got {settings.spp}; {exc}") from None
    cam = loaded.scene.camera
    film_curves = None
    if loaded.scene.pipeline is not None and cam.sensor.sensitivities and "spectral" in name:
        from lenssim.pipeline.chain import film_channel_curves

        film_curves = film_channel_curves(cam.sensor.sensitivities, cam.sensor.quantum_efficiency)
    d = to_mitsuba.scene_dict(geom, loaded, passes[0], sensor=sensor, film_curves=film_curves)
    plan = slices = None
    if sensor is None:
        plan = motion.plan_time(loaded.scene, geom)
        if plan.objects:
            plan = motion.plan_time(loaded.scene, geom, bounding_points(d, loaded, list(plan.objects)))
        if plan.objects:
            slices = TimeSlices(plan, loaded)
    seed = settings.seed
    band_rows = None
    if band is not None:
        if slices is not None:
            raise ValueError("a scene with moving objects renders in time slices; it cannot be tiled")
        first, rows, index = band
        if rows_mod.exact_rows_reason(name, settings.sampler) is None:
            band_rows = (int(first), int(rows))  # the whole film's samples (lenssim/rendering/rows.py)
        else:
            d["sensor"]["film"].update(
                crop_offset_x=0, crop_offset_y=int(first), crop_width=w, crop_height=int(rows)
            )
            seed = band_seed(seed, index)
    spp_rendered = rendered_spp(settings.sampler, passes)
    if spp_rendered > MAX_RENDERED_SPP:
        raise _spp_error(
            loaded,
            f"got {settings.spp}; the {settings.sampler} sampler rounds it to {spp_rendered} samples "
            f"per pixel, above the limit {MAX_RENDERED_SPP} (2**24)",
        )
    t0 = time.perf_counter()
    image = render_dict(d, passes, seed, slices, reuse=reuse, progress=progress, band_rows=band_rows)
    aov = None
    if settings.aovs and sensor is None:
        if band is not None:
            raise ValueError("render.aovs is not written by a tiled render; render without --tiles")
        aov = _render_aovs(d, passes, seed, plan if slices is not None else None, loaded, geom)
    result = RenderResult(
        image=image,
        geometry=geom,
        variant=name,
        spp=settings.spp,
        seed=settings.seed,
        passes=passes,
        render_seconds=time.perf_counter() - t0,
        spectral_film=film_curves is not None,
        time=plan,
        aovs=aov,
        spp_rendered=spp_rendered,
    )
    if band is not None or sensor is not None:
        return result
    return finish(result, loaded)


def _render_aovs(d: dict, passes, seed: int, plan, loaded: LoadedScene, geom) -> dict:
    """The AOV pass: the image's rays again, through ``lenssim_aov`` (:mod:`lenssim.rendering.aovs`).

    Always on a box-filtered film, whatever ``render.filter``: Mitsuba draws a sample's film
    position as pixel + U[0, 1)² before the filter is consulted (lenssim's films keep
    ``sample_border`` off), so the rays are the image's (``tests/test_aovs.py``), and
    the box gives each sample to its own pixel with weight 1. A wider filter (lanczos, mitchell)
    would spread samples over neighbours with negative weights, making the mean over hits an
    extrapolation beyond every surface.
    """
    from lenssim.rendering import aovs

    aovs.register()
    w, h = geom.resolution
    film = to_mitsuba.film_dict(w, h, "box")
    slices = TimeSlices(plan, loaded) if plan is not None else None
    raw = render_dict(aovs.aov_scene_dict(d, film), passes, seed, slices)
    xml = loaded.scene.mitsuba_scene
    return aovs.develop(raw, loaded.scene.render.aovs, geom, xml.unit_m if xml is not None else 1.0)


def band_seed(seed: int, index: int) -> int:
    """The sampler seed of row band ``index`` of a tiled render made of film crop windows (a scalar
    variant or a sampler other than independent, :func:`lenssim.rendering.rows.exact_rows_reason`):
    the scene's seed for band 0.

    Mitsuba seeds a sample by its index in the film's crop window, so a band of rows draws other
    numbers than the same rows of the whole film (``docs/sweeps.md``); distinct seeds keep the
    bands' noise independent, and the first band draws the same samples as the untiled render's first rows."""
    return seed if index == 0 else pass_seed(seed ^ 0x5BD1E995, index)


def finish(result: RenderResult, loaded: LoadedScene) -> RenderResult:
    """Diffraction and the sensor pipeline on a rendered irradiance image (in place)."""
    geom, cam = result.geometry, loaded.scene.camera
    t0 = time.perf_counter()
    if cam.diffraction != "none":
        result.image = apply_camera_diffraction(result.image, geom, cam.diffraction)
    result.render_seconds += time.perf_counter() - t0
    if loaded.scene.pipeline is not None:
        from lenssim.pipeline import chain

        t1 = time.perf_counter()
        result.sensor = chain.run(result.image, loaded, geom, spectral_film=result.spectral_film)
        result.pipeline_seconds = time.perf_counter() - t1
    return result
