#!/usr/bin/env python3
"""Make the figure gallery: every available figure at draft quality into docs/images/figures/,
and docs/figures.md listing them with the command that makes each (and the unavailable ones
with the reason).

Usage: ``.venv/bin/python tools/make_gallery.py [NAME ...]`` (default: every available figure).

The committed PNGs are kept under 150 KB: drawn at 80 dpi (1024 px wide), then reduced to a
256-colour palette if still larger; the command stays in the PNG's text chunk and the full
record (command, resolved scenes) in the sidecar JSON beside it.
"""

from __future__ import annotations

import io
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

MAX_BYTES = 145_000
OUT = ROOT / "docs" / "images" / "figures"
DOC = ROOT / "docs" / "figures.md"


def _small_png(data: bytes) -> bytes:
    from PIL import Image, PngImagePlugin

    if len(data) < MAX_BYTES:
        return data
    img = Image.open(io.BytesIO(data))
    info = PngImagePlugin.PngInfo()
    for k, v in img.text.items():
        info.add_text(k, v)
    for colours in (256, 128, 64, 32):
        small = img.convert("RGB").quantize(
            colors=colours, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE
        )
        buf = io.BytesIO()
        small.save(buf, format="PNG", pnginfo=info, optimize=True)
        if buf.tell() < MAX_BYTES:
            break
    return buf.getvalue()


def _measured_line(sidecar: Path) -> list[str]:
    """The figure's scalar measured values (from its sidecar, draft quality), as one line."""
    import json

    try:
        measured = json.loads(sidecar.read_text(encoding="utf-8")).get("measured", {})
    except (OSError, ValueError):
        return []
    scalars = [(k, v) for k, v in measured.items() if isinstance(v, int | float) and not isinstance(v, bool)]
    if not scalars:
        return []
    return ["Measured (draft): " + ", ".join(f"`{k}` = {v:.4g}" for k, v in scalars) + ".", ""]


def main(names: list[str]) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lenssim import figures
    from lenssim.io.atomic import atomic_write_bytes, atomic_write_text

    names = names or figures.available()
    timings = {}
    for name in names:
        t0 = time.perf_counter()
        fig = figures.make(name, quality="draft")
        path, _ = figures.save(fig, OUT / f"{name}.png")  # the PNG and its sidecar JSON
        for dpi in (80, 64, 50):  # a busy figure (many noisy panels) is drawn smaller
            data = _small_png(figures.figure_bytes(fig, "png", dpi=dpi))
            if len(data) < MAX_BYTES:
                break
        plt.close(fig)
        atomic_write_bytes(path, data)
        timings[name] = time.perf_counter() - t0
        print(f"{name}: {timings[name]:.1f} s, {path.stat().st_size / 1000:.0f} kB", flush=True)

    lines = [
        "# Figure gallery",
        "",
        "Every figure `lenssim figure` makes, at draft quality (renders at most 256 px wide, 16 spp;",
        "`--quality final` renders at the scenes' own resolution and spp and writes 1920 px wide).",
        "Each prediction drawn comes from `lenssim.optics.analytic` (or `lenssim.geometry`,",
        "`lenssim.calibration`, the camera's own projection), each measured point from",
        "`lenssim.validation` on the render shown. Each PNG carries its command in the text chunk",
        "`lenssim:command`; the sidecar JSON beside it holds the command and every rendered scene,",
        "resolved with its overrides. Regenerate with `.venv/bin/python tools/make_gallery.py`.",
        "",
        "```sh",
        "lenssim figure --list                        # every figure, available or why not",
        "lenssim figure aperture-sweep -o figures/    # → figures/aperture-sweep.png + .json",
        "lenssim figure aperture-sweep --quality final --format pdf --png-exposure shared",
        "lenssim figure --all -o figures/",
        "```",
        "",
        'From Python: `fig = lenssim.figures.make("aperture-sweep")` returns the matplotlib Figure;',
        '`lenssim.figures.save(fig, "a.svg")` writes it (deterministic bytes) and its sidecar.',
        "",
        "**Less grain at equal spp.** Figures whose measurements are means (a blur, a depth of best",
        "focus, a chromaticity: `depth-from-focus`, the point images of `pinhole-size`, `white-balance`)",
        "render with Mitsuba's `ldsampler` (`lenssim.figures._base.FIGURE_SAMPLER`); the others keep",
        "`independent`, and any figure takes `--set render.sampler=ldsampler` (or `stratified`,",
        "`multijitter`, `orthogonal`). All are unbiased with the lenssim camera; at a draft's 16 spp",
        "on a 256×170 uniform region the pixel variance is 0.42× (`stratified`), 0.16× (`multijitter`)",
        "and 0.094× (`ldsampler`) that of `independent`",
        "(`tests/figures/test_figures.py::test_low_discrepancy_samplers_reduce_grain_at_equal_spp_without_bias`).",
        "`lenssim validate` and the tests keep `independent`: their tolerances assume σ/√spp.",
        "",
        "**Denoiser: not used.** An Intel Open Image Denoise binding does install from PyPI",
        "(`pyoidn` 2.5.1.0, an 87 MB manylinux wheel, needs `cffi`); on the same 16 spp furnace plane",
        "it cut the pixel standard deviation from 0.0316 to 0.0032 in 0.25 s but moved the mean by",
        "−0.21 % (7 standard errors): a learned filter changes values, so it could serve only images",
        "shown for looks, never a measured point, and lenssim does not depend on it (yet).",
        "",
        "**Depth and normals.** `depth-from-focus` takes its ground truth from the depth AOV",
        "(`render.aovs: [depth]` → `aovs.exr`, camera-frame z in metres; [outputs.md](outputs.md)).",
        "",
    ]
    for name, spec in figures.FIGURES.items():
        if spec.func is None:
            continue
        lines += [
            f"## {name}",
            "",
            f"{spec.summary}.",
            "",
            *_measured_line(OUT / f"{name}.json"),
            f"```sh\nlenssim figure {name}\n```",
            "",
            f"![{name}](images/figures/{name}.png)",
            "",
        ]
    missing = [(name, spec) for name, spec in figures.FIGURES.items() if spec.func is None]
    lines += ["## Not available yet", ""]
    if not missing:
        lines.append("None: every figure of the list is available.")
    else:
        lines += ["| figure | why |", "|---|---|"]
    for name, spec in missing:
        lines.append(f"| `{name}` ({spec.summary}) | {spec.unavailable} |")
    atomic_write_text(DOC, "\n".join(lines) + "\n")
    print(f"{DOC.relative_to(ROOT)}: {len(figures.available())} figures")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
