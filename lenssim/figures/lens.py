"""Real-lens figures (camera model lens_system): spherical and chromatic aberration, the achromat.

Predictions are the exact ray trace (:func:`lenssim.optics.lens_trace.spot_diagram_mm`), measured
values the second moment of the rendered point image (:mod:`lenssim.validation.measure`).
"""

from __future__ import annotations

import numpy as np

from lenssim.figures._base import OKABE_ITO as C
from lenssim.figures._base import FigureSpec, new_figure, show_image, srgb


def _rms_radius_mm(x, y):
    return float(np.sqrt(np.mean((x - x.mean()) ** 2 + (y - y.mean()) ** 2)))


def spherical_aberration(ctx):
    """A plano-convex singlet at f/2: rendered far points, the traced spot diagram at f/2 and f/5.6."""
    from lenssim.optics.lens_trace import lens_camera, spot_diagram_mm

    # the f/2 halo spreads each point over millimetres: it needs the scene's spp even in a draft
    spp = {"test": 16, "draft": 256}.get(ctx.quality.name)
    res = ctx.render("spherical_aberration.yaml", [f"render.spp={spp}"] if spp else [])
    g = res.geometry
    cam = g.lens
    pitch_um = g.pixel_pitch_mm[0] * 1000
    grid = {"test": 41, "draft": 121}.get(ctx.quality.name, 201)
    x2, y2 = spot_diagram_mm(cam, (0.0, 0.0, -1e6), grid=grid)
    slow = lens_camera(cam.prescription, f_number=5.6, sensor_distance_mm=cam.sensor_distance_mm)
    x5, y5 = spot_diagram_mm(slow, (0.0, 0.0, -1e6), grid=grid)
    rms2, rms5 = _rms_radius_mm(x2, y2), _rms_radius_mm(x5, y5)
    lum = res.image.mean(-1)
    cu, cv = g.K[0, 2], g.K[1, 2]
    ctx.measured["rms_spot_radius_um"] = {"trace_f2": 1000 * rms2, "trace_f5.6": 1000 * rms5}
    fig, axes = new_figure(1, 3, height_in=4.4, width_ratios=[1.5, 1, 1])
    ax = axes[0, 0]
    h, w = lum.shape
    ext = (
        (np.array([-0.5, w - 0.5]) - cu) * pitch_um / 1000,
        (np.array([h - 0.5, -0.5]) - cv) * pitch_um / 1000,
    )
    ax.imshow(
        np.log10(np.maximum(lum / lum.max(), 1e-4)),
        cmap="cividis",
        vmin=-3,
        vmax=0,
        extent=(*ext[0], *ext[1]),
        interpolation="nearest",
    )
    t = np.linspace(0, 2 * np.pi, 200)
    r_max = float(np.hypot(x2 - x2.mean(), y2 - y2.mean()).max())
    ax.plot(
        r_max * np.cos(t), r_max * np.sin(t), "--", color=C["orange"], lw=1.5, label="traced halo edge, f/2"
    )
    ax.set_title("render f/2, log₁₀ E/E_max")
    ax.set_xlabel("x on the sensor (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(loc="lower left", fontsize=11, framealpha=0.85)
    axes = axes[:, 1:]
    for ax, (x, y, n, rms) in zip(axes[0], ((x2, y2, 2.0, rms2), (x5, y5, 5.6, rms5)), strict=True):
        ax.plot(1000 * (x - x.mean()), 1000 * (y - y.mean()), ",", color=C["blue"], alpha=0.5)
        ax.plot(1000 * rms * np.cos(t), 1000 * rms * np.sin(t), "--", color=C["orange"], lw=1.5)
        lim = 1000 * max(np.abs(x - x.mean()).max(), 1e-3)
        ax.set_xlim(-lim, lim)
        ax.set_ylim(lim, -lim)
        ax.set_aspect("equal")
        ax.set_title(f"traced spot, f/{n:g}: RMS {1000 * rms:.1f} µm", fontsize=13)
        ax.set_xlabel("x on the sensor (µm)")
    axes[0, 0].set_ylabel("y (µm)")
    fig.suptitle(
        "Spherical aberration of a plano-convex singlet (flat side first): far points at the paraxial focus"
    )
    fig.tight_layout()
    return fig


def _colour_figure(ctx, scenes, title):
    from lenssim.optics.lens_trace import spot_diagram_mm

    spp = {"test": ["render.spp=4"], "draft": ["render.spp=64"]}.get(ctx.quality.name, [])
    renders = [(label, ctx.render(scene, spp)) for label, scene in scenes]
    wl = np.linspace(440, 660, {"test": 5, "draft": 12}.get(ctx.quality.name, 23))
    grid = {"test": 31, "draft": 81}.get(ctx.quality.name, 151)
    n = len(renders)
    fig = new_figure(1, 1, height_in=4.6)[0]
    fig.clear()
    gs = fig.add_gridspec(1, 2 * n + 1, width_ratios=[1, 0.6] * n + [1.5])
    ax_curve = fig.add_subplot(gs[0, -1])
    for j, ((label, res), col) in enumerate(zip(renders, (C["vermillion"], C["blue"]), strict=False)):
        g = res.geometry
        img = res.sensor.srgb_linear if res.sensor is not None else res.image
        s = ctx.exposures([img])[0]
        ax = fig.add_subplot(gs[0, 2 * j])
        show_image(ax, srgb(img, s), label, pixel_axes=False)
        h, w = img.shape[:2]
        q = max(6, w // 8)
        u0, v0 = int(w * 0.62), int(h * 0.30)
        from matplotlib.patches import Rectangle

        ax.add_patch(Rectangle((u0 - 0.5, v0 - 0.5), q, q, fill=False, ec=C["yellow"], lw=2))
        az = fig.add_subplot(gs[0, 2 * j + 1])
        az.imshow(srgb(img[v0 : v0 + q, u0 : u0 + q], s), interpolation="nearest")
        az.set_xticks([])
        az.set_yticks([])
        az.set_title("zoom", fontsize=12)
        cam = g.lens
        z_mm = -1000.0 * (cam.focus_distance_m or 1e3)
        rms = []
        for lam in wl:
            x, y = spot_diagram_mm(cam, (0.0, 0.0, z_mm), indices=cam.indices_at(float(lam)), grid=grid)
            rms.append(1000 * _rms_radius_mm(x, y))
        ax_curve.plot(wl, rms, "-o", color=col, ms=4, label=label)
        ctx.measured[f"rms_spot_um_{label}"] = {
            f"{lam:.0f}nm": float(r) for lam, r in zip(wl, rms, strict=True)
        }
    ax_curve.set_xlabel("wavelength λ (nm)")
    ax_curve.set_ylabel("on-axis RMS spot radius (µm)")
    ax_curve.set_title("traced at the d-line focus", fontsize=13)
    ax_curve.grid(alpha=0.3)
    ax_curve.legend(fontsize=12)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def chromatic_aberration(ctx):
    """A plano-convex singlet (spectral render): colour fringes, and the traced spot against λ."""
    return _colour_figure(
        ctx,
        [("singlet 50 mm f/4", "chromatic_aberration.yaml")],
        "Chromatic aberration: each wavelength focuses at its own distance (N-BK7 dispersion)",
    )


def achromat(ctx):
    """The singlet against a crown–flint achromat: fringes and the traced spot against λ."""
    return _colour_figure(
        ctx,
        [("singlet 50 mm f/4", "chromatic_aberration.yaml"), ("achromat 100 mm f/4", "achromat.yaml")],
        "Achromat: a crown–flint doublet brings F and C to one focus",
    )


FIGURES = [
    FigureSpec(
        "spherical-aberration",
        "rendered far points and traced spot diagrams of a singlet at f/2, f/5.6",
        spherical_aberration,
    ),
    FigureSpec(
        "chromatic-aberration",
        "colour fringes of a singlet and its traced spot against wavelength",
        chromatic_aberration,
    ),
    FigureSpec(
        "achromat",
        "singlet against achromat: fringes and traced spot against wavelength",
        achromat,
        series=True,
    ),
]
