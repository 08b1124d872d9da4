"""What every figure shares: qualities, the preview scale, rendering with a record, exposure, style.

Only ``lenssim.figures`` imports matplotlib (``import lenssim`` and ``lenssim render`` stay light).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lenssim.scene.loader import SceneError

#: The repository's example scenes, which most figures start from.
SCENES = Path(__file__).resolve().parents[2] / "scenes"

#: Okabe & Ito (2008), "Color Universal Design": distinguishable with every common colour-vision
#: deficiency (matplotlib's default tab10 is not).
OKABE_ITO = {
    "black": "#000000",
    "orange": "#E69F00",
    "sky": "#56B4E9",
    "green": "#009E73",
    "yellow": "#F0E442",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "purple": "#CC79A7",
}
CYCLE = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442"]

#: The sampler of figures whose measurements are means (a blur, a depth of best focus, a
#: chromaticity): Mitsuba's ``ldsampler`` (scrambled low-discrepancy points) is unbiased with the
#: lenssim camera and has 0.09× the pixel variance of ``independent`` at 16 spp on a uniform
#: region (tests/figures/test_figures.py::
#: test_low_discrepancy_samplers_reduce_grain_at_equal_spp_without_bias).
#: Never for validation, whose tolerances assume independent samples (σ/√spp).
FIGURE_SAMPLER = "ldsampler"


@dataclass(frozen=True)
class FigureSpec:
    """A registered figure: its name, one line, its function (``None``: unavailable) and why not."""

    name: str
    summary: str
    func: object | None
    unavailable: str | None = None
    series: bool = False  # a series of images: png_exposure defaults to shared


@dataclass(frozen=True)
class Quality:
    """How hard a figure works: its longest image side in pixels, its spp and its output dpi.

    The figure is 12.8 in wide, so ``dpi = 150`` is 1920 px; text is 14 pt, ≥ 12 pt at 1920 px.
    """

    name: str
    max_width_px: int | None  # None: the scene's own resolution
    spp: int | None  # None: the scene's own spp
    dpi: int
    series: int  # how many steps a series has at most


QUALITIES = {
    "test": Quality("test", 48, 4, 30, 3),
    "draft": Quality("draft", 256, 16, 80, 6),
    "final": Quality("final", None, None, 150, 8),
}

FIG_WIDTH_IN = 12.8
FONT_PT = 14


def preview_overrides(loaded, max_width_px: int | None) -> list[str]:
    """``--set`` overrides that lower a scene's resolution without changing its physics.

    The sensor keeps ``width_mm`` (so field of view, blur in millimetres and irradiance, a
    per-area quantity, stay the same); the pixel pitch grows by W/W′; intrinsics given in pixels
    are scaled with it (f_px ∝ 1/pitch; a pixel centre u maps to (u + ½)·s − ½).

    Examples
    --------
    >>> class C:  # a stand-in for a LoadedScene's camera
    ...     class sensor: resolution = [640, 480]
    ...     intrinsics = None
    >>> class L:
    ...     class scene: camera = C
    >>> preview_overrides(L, 160)
    ['camera.sensor.resolution=[160, 120]']
    >>> preview_overrides(L, None)
    []
    """
    cam = loaded.scene.camera
    w, h = cam.sensor.resolution
    if max_width_px is None or w <= max_width_px:
        return []
    w2 = int(max_width_px)
    s = w2 / w
    h2 = max(1, round(h * s))
    out = [f"camera.sensor.resolution=[{w2}, {h2}]"]
    k = getattr(cam, "intrinsics", None)
    if k is not None:
        out += [
            f"camera.intrinsics.fx={k.fx * s!r}",
            f"camera.intrinsics.fy={k.fy * s!r}",
            f"camera.intrinsics.cx={(k.cx + 0.5) * s - 0.5!r}",
            f"camera.intrinsics.cy={(k.cy + 0.5) * s - 0.5!r}",
            f"camera.intrinsics.skew={(k.skew or 0.0) * s!r}",
        ]
    return out


class FigureSceneError(SceneError):
    """A figure's scene made invalid (or its measurement meaningless) by the user's settings:
    ``figure NAME: --set SPEC: key: message``, one line. The figure's scenes are built in code,
    so the location is the figure and the ``--set`` to blame, not a file and line."""

    def __init__(self, figure: str, where: str, key: str, message: str):
        super().__init__(f"figure {figure}", where, key, message)
        self.figure, self.where = figure, where
        head = f"figure {figure}: {where}: " if where else f"figure {figure}: "
        self.args = (f"{head}{self.key}: {self.message}",)

    def __reduce__(self):
        return (type(self), (self.figure, self.where, self.key, self.message))


def figure_scene_error(figure: str, where: str, key: str, message: str) -> FigureSceneError:
    """A :class:`FigureSceneError` (``lenssim figure`` prints it as one line, exit status 2)."""
    return FigureSceneError(figure, where, key, message)


#: The keys the quality's preview scale sets (:func:`preview_overrides`).
_PREVIEW_KEYS = (("camera", "sensor", "resolution"), ("camera", "intrinsics"))


def _in_preview(path) -> bool:
    """Whether a key path is, or holds, a key the preview scale sets."""
    return any(path[: len(k)] == k or k[: len(path)] == path for k in _PREVIEW_KEYS)


def _without_preview(value, path):
    """``value`` (the resolved value at ``path``) without the keys the preview scale sets."""
    import copy

    for k in _PREVIEW_KEYS:
        if path[: len(k)] == k:
            return None
        if k[: len(path)] == path and isinstance(value, dict):
            value = copy.deepcopy(value)
            node = value
            for part in k[len(path) : -1]:
                node = node.get(part) if isinstance(node, dict) else None
            if isinstance(node, dict):
                node.pop(k[-1], None)
    return value


def _at_sets(specs) -> str:
    return " ".join(f"--set {s}" for s in specs)


@dataclass
class Context:
    """What a figure function gets: the quality, the user's ``--set`` and the exposure rule.

    ``render`` records every scene it renders (resolved, with its overrides) for the sidecar.
    """

    quality: Quality
    overrides: list[str] = field(default_factory=list)
    png_exposure: str = "shared"
    records: list[dict] = field(default_factory=list)
    measured: dict = field(default_factory=dict)
    figure: str = "?"
    _applied: dict = field(default_factory=dict, repr=False)

    def _load_raw(self, scene, over):
        import lenssim

        if isinstance(scene, dict):
            return lenssim.scene_from_data(scene, overrides=over)
        path = Path(scene)
        if not path.exists() and (SCENES / path).exists():
            path = SCENES / path
        return lenssim.load_scene(path, overrides=over)

    def _blame(self, scene, overrides, exc):
        """The user's ``--set`` that made a figure's scene invalid: the first whose addition fails
        (the figure's own overrides applied after it, as in :meth:`load`)."""

        user = list(self.overrides)
        named = next((o for o in user if isinstance(exc.line, str) and exc.line == f"--set {o}"), None)
        if named is None:
            for k in range(1, len(user) + 1):
                try:
                    self._load_raw(scene, user[:k] + list(overrides))
                except SceneError:
                    named = user[k - 1]
                    break
        if named is None:  # not the user's: the figure's own scene (a bug), where the loader says
            return figure_scene_error(self.figure, f"{exc.file}:{exc.line}", exc.key, exc.message)
        return figure_scene_error(self.figure, f"--set {named}", exc.key, exc.message)

    def _check_resolution(self, scene, overrides, loaded, min_width_px: int, square: bool) -> None:
        """Refuse a user's resolution smaller than the figure's render at ``--quality test`` (the
        smallest its measurement is built and tested at), or not square where it must be."""
        w, h = loaded.scene.camera.sensor.resolution
        own = self._load_raw(scene, list(overrides)).scene.camera.sensor.resolution
        if [w, h] == list(own):
            return
        w0, h0 = own
        fw = min(w0, max(QUALITIES["test"].max_width_px, min_width_px))
        fh = h0 if fw == w0 else max(1, round(h0 * fw / w0))
        culprits = [o for o in self.overrides if o.replace(" ", "").startswith(("camera.sensor", "camera="))]
        where = _at_sets(culprits or self.overrides)
        if w < fw or h < fh:
            raise figure_scene_error(
                self.figure,
                where,
                "camera.sensor.resolution",
                f"got {w}×{h} px; this figure needs at least {fw}×{fh} px for this render (its size "
                "at --quality test, the smallest its measurement is built and tested at)",
            )
        if square and w != h:
            raise figure_scene_error(
                self.figure,
                where,
                "camera.sensor.resolution",
                f"got {w}×{h} px; this figure's point-spread render needs a square sensor "
                f"(its measured PSF is compared with a square kernel), e.g. [{max(w, h)}, {max(w, h)}]",
            )

    def load(self, scene, overrides=(), min_width_px: int = 0, square: bool = False):
        """A scene (path under scenes/, path, or mapping) with the user's overrides, then ``overrides``.

        ``min_width_px``: a floor under the quality's width, for figures whose measurement needs
        a few pixels across a feature (thin strips). ``square``: the render must stay square.

        A user's ``--set`` that makes the scene invalid, or that sets a resolution below the
        figure's render at ``--quality test`` (a measurement on a 3×3 image means nothing), is
        refused as ``figure NAME: --set SPEC: key: message``; so is a ``--set`` of a key the
        figure sets itself (the scene rendered does not have the user's value there).
        """
        import lenssim

        first = list(self.overrides) + list(overrides)
        try:
            loaded = self._load_raw(scene, first)
        except SceneError as exc:
            if not self.overrides:
                raise
            raise self._blame(scene, overrides, exc) from None
        if self.overrides:
            self._check_resolution(scene, overrides, loaded, min_width_px, square)
        # The preview scale comes last, so that keys in pixels (intrinsics) set by the figure or
        # the user are scaled with the resolution.
        width = self.quality.max_width_px
        extra = preview_overrides(loaded, None if width is None else max(width, min_width_px))
        if self.quality.spp is not None and not any(o.startswith("render.spp=") for o in overrides):
            extra.append(f"render.spp={min(self.quality.spp, loaded.scene.render.spp)}")
        if extra:
            loaded = lenssim.scene_from_data(
                loaded.scene.model_dump(mode="python", exclude_unset=True),
                overrides=extra,
                source=loaded.source,
                base_dir=loaded.base_dir,
                name=loaded.name,
            )
        if self.overrides:
            self._check_not_overridden(scene, overrides, loaded)
        all_over = first + extra
        self._applied[id(loaded)] = all_over  # for the record
        return loaded

    def _check_not_overridden(self, scene, overrides, loaded) -> None:
        """Refuse a user's ``--set``/``--unset`` whose key the figure sets itself (a key it
        varies across its panels, or fixes for the quality: ``render.spp``, the preview's
        resolution), instead of rendering silently without it.

        What the user asked is the figure's scene with the user's overrides applied last; each
        user key is compared there and in the scene the figure renders (both resolved)."""
        from lenssim.scene.loader import UNSET_PREFIX, _split_key

        try:
            asked = self._load_raw(scene, list(overrides) + list(self.overrides)).scene
            asked_data = asked.model_dump(mode="json")
        except SceneError:
            asked_data = None  # the user's value is invalid here: the figure replaced it
        got_data = loaded.scene.model_dump(mode="json")
        missing = object()

        def at(data, path):
            for part in path:
                if isinstance(data, dict) and not isinstance(part, int) and part in data:
                    data = data[part]
                elif isinstance(data, list) and isinstance(part, int) and part < len(data):
                    data = data[part]
                else:
                    return missing
            return data

        fig_keys = [_split_key(o.removeprefix(UNSET_PREFIX).partition("=")[0].strip()) for o in overrides]
        for spec in self.overrides:
            unset = spec.startswith(UNSET_PREFIX)
            key = spec[len(UNSET_PREFIX) :].strip() if unset else spec.partition("=")[0].strip()
            path = _split_key(key)
            if not path:
                continue
            own = any(k and (k[: len(path)] == path or path[: len(k)] == k) for k in fig_keys)
            if asked_data is None and not own:
                continue  # only the keys the figure's own overrides touch can have been replaced
            if asked_data is not None:
                a, g = at(asked_data, path), at(got_data, path)
                if not own and self.quality.max_width_px is not None and _in_preview(path):
                    # the quality's preview scale (resolution, intrinsics in pixels) is applied to
                    # the user's resolution as to the scene's own: compared without it
                    a, g = _without_preview(a, path), _without_preview(g, path)
                if a == g:
                    continue
            why = self._why_overridden(path, own)
            shown = spec if unset else f"--set {spec}"
            raise FigureSceneError(
                self.figure,
                shown,
                key,
                f"set by the figure itself ({why}); it cannot be overridden, nothing was written",
            )

    def _why_overridden(self, path, own: bool) -> str:
        """Why the figure's value of ``path`` wins: its own overrides (``own``) or the quality."""
        q = self.quality
        if own:
            return "it varies or fixes this key for its measurement"
        if path[:2] == ("render", "spp") and q.spp is not None:
            return (
                f"--quality {q.name} renders at most {q.spp} spp; use --quality final for the scene's own spp"
            )
        return "it varies or fixes this key for its measurement"

    def render(self, scene, overrides=(), min_width_px: int = 0, square: bool = False):
        """Render ``scene`` (see :meth:`load`) and record it.

        Each render is a plain :func:`lenssim.render`: keeping one Mitsuba scene across a series
        (``lenssim.rendering.renderer.SceneReuse``, as ``lenssim sweep`` does) gave the same bytes
        but no measurable gain at these sizes (test quality, all figures: 33 s vs 31 s on 2 busy
        cores).
        """
        import lenssim

        loaded = scene if hasattr(scene, "geometry") and not isinstance(scene, dict) else None
        if loaded is None:
            loaded = self.load(scene, overrides, min_width_px, square)
        t0 = time.perf_counter()
        try:
            result = lenssim.render(loaded)
        except SceneError as exc:
            if not self.overrides or str(exc).startswith("figure "):
                raise
            # refused by the renderer's checks (the image is black, ...): the user's settings
            where = exc.line if isinstance(exc.line, str) else _at_sets(self.overrides)
            raise figure_scene_error(self.figure, where, exc.key, exc.message) from None
        self.records.append(
            {
                "source": str(loaded.source) if loaded.source else None,
                "overrides": self._applied.get(id(loaded), []),
                "render_seconds": round(time.perf_counter() - t0, 3),
                "scene": loaded.resolved(),
            }
        )
        return result

    def exposures(self, images) -> list[float]:
        """Display scales for a series of linear images, by ``png_exposure``.

        ``auto``: each image its own 99th-percentile scale; ``shared``: the smallest of those
        (the brightest image's), for every image, so differences in exposure stay visible; a
        number: that scale for every image.
        """
        from lenssim.io.png import preview_scale

        if self.png_exposure == "auto":
            return [preview_scale(im) for im in images]
        if self.png_exposure == "shared":
            s = min(preview_scale(im) for im in images)
            return [s] * len(images)
        s = float(self.png_exposure)
        return [s] * len(images)


def parse_png_exposure(value: str) -> str:
    """``auto``, ``shared`` or a positive number (as a string); ``ValueError`` otherwise."""
    if value in ("auto", "shared"):
        return value
    x = float(value)
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"--png-exposure: expected auto, shared or a positive scale, got {value!r}")
    return value


def srgb(image, scale: float) -> np.ndarray:
    """A linear image as display sRGB (uint8), the same encoding as the render's ``image.png``."""
    from lenssim.io.png import to_srgb8

    return to_srgb8(np.asarray(image, dtype=np.float32), scale)


def style():
    """matplotlib set up for slides: Agg, 14 pt text, Okabe–Ito cycle, fixed SVG hash salt."""
    import matplotlib

    matplotlib.use("Agg", force=False) if os.environ.get("MPLBACKEND") is None else None
    import matplotlib.pyplot as plt
    from cycler import cycler

    plt.rcParams.update(
        {
            "font.size": FONT_PT,
            "axes.titlesize": FONT_PT,
            "axes.labelsize": FONT_PT,
            "xtick.labelsize": FONT_PT - 1,
            "ytick.labelsize": FONT_PT - 1,
            "legend.fontsize": FONT_PT - 1,
            "figure.titlesize": FONT_PT + 2,
            "axes.prop_cycle": cycler(color=CYCLE),
            "image.cmap": "cividis",
            "svg.hashsalt": "lenssim",
            "svg.fonttype": "path",
            "pdf.fonttype": 42,
            "axes.grid": False,
            "lines.linewidth": 2.0,
        }
    )
    return plt


def new_figure(nrows=1, ncols=1, height_in=None, **kw):
    """A figure 12.8 in wide (1920 px at 150 dpi) with a grid of axes."""
    plt = style()
    height_in = height_in or FIG_WIDTH_IN * 0.5
    fig, axes = plt.subplots(nrows, ncols, figsize=(FIG_WIDTH_IN, height_in), squeeze=False, **kw)
    return fig, axes


def show_image(ax, rgb8, title=None, pixel_axes=True):
    """An sRGB image in pixel coordinates (u right, v down, pixel centres at integers)."""
    h, w = rgb8.shape[:2]
    ax.imshow(rgb8, extent=(-0.5, w - 0.5, h - 0.5, -0.5), interpolation="nearest")
    if title:
        ax.set_title(title)
    if pixel_axes:
        ax.set_xlabel("u (px)")
        ax.set_ylabel("v (px)")
    else:
        ax.set_xticks([])
        ax.set_yticks([])
