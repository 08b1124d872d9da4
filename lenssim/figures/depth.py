"""Figures that need the depth AOV (``render.aovs``) for their ground truth."""

from __future__ import annotations

import numpy as np

from lenssim.figures._base import FIGURE_SAMPLER, FigureSpec, new_figure, show_image, srgb
from lenssim.figures._base import OKABE_ITO as C

#: Focus stack lengths by quality.
_STEPS = {"test": 4, "draft": 8}
#: The focus measure's window (pixels at 256 px width; scaled with the image).
_WINDOW_PX_AT_256 = 15


def _dff_scene(spp):
    """A tilted checkered wall (z about 1.3 → 2.8 m across the frame) and a checkered card at 1.25 m."""
    check = {"checkerboard": {"squares": [120, 90], "colors": [0.85, 0.08]}}
    return {
        "name": "depth_from_focus",
        "render": {"spp": spp, "seed": 11, "integrator": "direct", "sampler": FIGURE_SAMPLER},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": 36.0, "resolution": [384, 256]},
            "focal_length_mm": 50.0,
            "f_number": 1.4,
            "focus_distance_m": 1.6,
            "pose": {"position": [0, 0, 0], "look_at": [0, 0, 1], "up": [0, -1, 0]},
        },
        "objects": [
            # Normal (sin 50°, 0, −cos 50°): z = 1.8 m on the axis, nearer on the left.
            {
                "type": "rectangle",
                "center": [0, 0, 1.8],
                "size": [5.0, 3.6],
                "normal": [0.766, 0.0, -0.643],
                "reflectance": check,
            },
            {
                "type": "rectangle",
                "center": [-0.12, 0.1, 1.25],
                "size": [0.28, 0.22],
                "normal": [0, 0, -1],
                "reflectance": {"checkerboard": {"squares": [12, 9], "colors": [0.85, 0.08]}},
            },
        ],
        "lights": [{"type": "constant", "radiance": 1.0}],
    }


def _sharpness(lum, window_px):
    """Focus measure: local energy of the Laplacian, normalised by the local mean squared.

    S = ⟨(∇²G_σ * I)²⟩_w / ⟨I⟩_w² over a w×w box (Nayar & Nakagawa 1994 use the sum-modified
    Laplacian; the squared Laplacian is the variant of Subbarao & Choi 1993). Dividing by the
    local mean removes the frame-to-frame change of exposure as the image distance changes.
    """
    from scipy import ndimage

    # A Laplacian of Gaussian (σ = 1 px): the plain Laplacian amplifies Monte Carlo noise ~20×.
    lap = ndimage.gaussian_laplace(lum.astype(np.float64), 1.0)
    energy = ndimage.uniform_filter(lap**2, window_px)
    mean = ndimage.uniform_filter(lum.astype(np.float64), window_px)
    return energy / np.maximum(mean, 1e-12) ** 2


def _to_reference(values, fx, fx_ref, cx, cy):
    """Resample a (smooth) map of a frame focused elsewhere to the reference frame's pixels.

    Focusing changes the image distance, so the magnification (fx) breathes: reference pixel
    (u, v) sees what frame k shows at (cx + (u − cx)·fx/fx_ref, cy + (v − cy)·fx/fx_ref).
    """
    from scipy import ndimage

    h, w = values.shape
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    s = fx / fx_ref
    return ndimage.map_coordinates(values, [cy + (v - cy) * s, cx + (u - cx) * s], order=1, mode="nearest")


def depth_from_focus(ctx):
    """A focus stack, a per-pixel focus measure, the depth of best focus against the depth AOV."""
    from lenssim.optics import analytic

    n = _STEPS.get(ctx.quality.name, 12)
    near_m, far_m = 1.1, 3.2
    diopters = np.linspace(1 / near_m, 1 / far_m, n)  # defocus blur is linear in 1/distance
    focus_m = 1 / diopters
    data = _dff_scene(ctx.quality.spp or 64)
    ref = n // 2
    frames = []
    for k, s_m in enumerate(focus_m):
        over = [f"camera.focus_distance_m={float(s_m)!r}"] + (["render.aovs=[depth]"] if k == ref else [])
        frames.append(ctx.render(data, over, min_width_px=160))
    g_ref = frames[ref].geometry
    fx_ref, cx, cy = g_ref.K[0, 0], g_ref.K[0, 2], g_ref.K[1, 2]
    w_px = g_ref.resolution[0]
    window = max(5, round(_WINDOW_PX_AT_256 * w_px / 256) | 1)
    stack = np.stack(
        [
            _to_reference(_sharpness(r.image.mean(axis=2), window), r.geometry.K[0, 0], fx_ref, cx, cy)
            for r in frames
        ]
    )
    # Depth of best focus: the peak of the focus curve, refined by a parabola through the
    # peak and its neighbours in diopters (Subbarao & Choi 1993), clamped to the stack.
    k = np.argmax(stack, axis=0)
    kc = np.clip(k, 1, n - 2)
    take = lambda j: np.take_along_axis(stack, j[None], 0)[0]  # noqa: E731
    s0, s1, s2 = take(kc - 1), take(kc), take(kc + 1)
    den = s0 - 2 * s1 + s2
    off = np.where(den < 0, 0.5 * (s0 - s2) / np.where(den < 0, den, -1), 0.0)
    idx = np.clip(kc + np.clip(off, -1, 1), 0, n - 1)
    step_d = diopters[1] - diopters[0]
    d_est = diopters[0] + idx * step_d
    z_est = 1 / d_est
    z_true = frames[ref].aovs["depth.Z_m"].astype(np.float64)
    cov = frames[ref].aovs["coverage"]
    # Reliable pixels: a focus curve with a clear peak (peak ≥ 2× its smallest value), a whole
    # surface under the pixel, and a peak inside the stack (not at either end).
    contrast = stack.max(axis=0) / np.maximum(stack.min(axis=0), 1e-30)
    border = window // 2 + 1
    inner = np.zeros_like(cov, bool)
    inner[border:-border, border:-border] = True
    ok = (contrast >= 2) & (cov == 1) & (k > 0) & (k < n - 1) & inner & np.isfinite(z_true)
    err_d = np.abs(d_est - 1 / np.where(np.isfinite(z_true), z_true, np.inf))
    rel = np.abs(z_est - z_true) / z_true
    med_rel = float(np.median(rel[ok])) if ok.any() else float("nan")
    med_d = float(np.median(err_d[ok])) if ok.any() else float("nan")
    # Depth resolution the stack can give: one step of the stack is this blur change.
    step_blur_px = float(
        analytic.circle_of_confusion_mm(50.0, 1.4, focus_m[ref], 1 / (diopters[ref] + abs(step_d)))
        / g_ref.pixel_pitch_mm[0]
    )
    ctx.measured.update(
        {
            "focus_distances_m": [float(x) for x in focus_m],
            "reliable_pixel_fraction": float(ok.mean()),
            "median_relative_depth_error": med_rel,
            "median_error_diopters": med_d,
            "stack_step_diopters": float(abs(step_d)),
            "blur_px_of_one_step": step_blur_px,
        }
    )

    fig = new_figure(1, 1, height_in=8.6)[0]
    fig.clear()
    gs = fig.add_gridspec(2, 4, height_ratios=[1, 1.15])
    shown = [0, ref, n - 1]
    scales = ctx.exposures([frames[j].image for j in shown])
    for col, (j, s) in enumerate(zip(shown, scales, strict=True)):
        ax = fig.add_subplot(gs[0, col])
        show_image(ax, srgb(frames[j].image, s), f"focused at {focus_m[j]:.2f} m", pixel_axes=False)
    ax = fig.add_subplot(gs[0, 3])
    j = int(np.argmax(contrast * ok)) if ok.any() else 0
    pv, pu = np.unravel_index(j, ok.shape)
    ax.plot(diopters, stack[:, pv, pu] / stack[:, pv, pu].max(), "o-", color=C["blue"])
    ax.axvline(
        1 / z_true[pv, pu], color=C["vermillion"], ls="--", label=f"true 1/z = {1 / z_true[pv, pu]:.2f} D"
    )
    ax.axvline(d_est[pv, pu], color=C["green"], ls=":", label=f"peak {d_est[pv, pu]:.2f} D")
    ax.set_xlabel("focus 1/s (dioptres, 1/m)")
    ax.set_ylabel("focus measure (rel.)")
    ax.set_title(f"focus curve, px ({pu}, {pv})", fontsize=13)
    ax.legend(fontsize=10, loc="lower center")
    vmin, vmax = near_m, far_m
    for col, (img, title) in enumerate(
        [(z_true, "true z (depth AOV)"), (np.where(ok, z_est, np.nan), "depth from focus")]
    ):
        ax = fig.add_subplot(gs[1, col])
        im = ax.imshow(img, cmap="cividis", vmin=vmin, vmax=vmax, interpolation="nearest")
        ax.set_title(title, fontsize=13)
        ax.set_xticks([])
        ax.set_yticks([])
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02, label="z (m)")
    ax = fig.add_subplot(gs[1, 2:])
    zt, ze = z_true[ok], z_est[ok]
    ax.plot(zt, ze, ".", ms=2, alpha=0.3, color=C["blue"], rasterized=True)
    ax.plot([vmin, vmax], [vmin, vmax], "-", color=C["black"], lw=1.5, label="z_est = z_true")
    for s_m in focus_m:
        ax.axhline(s_m, color=C["orange"], lw=0.7, alpha=0.6)
    ax.plot([], [], "-", color=C["orange"], lw=0.7, label="stack focus distances")
    ax.set_xlim(vmin, vmax)
    ax.set_ylim(vmin, vmax)
    ax.set_xlabel("true depth z (m), depth AOV")
    ax.set_ylabel("depth from focus (m)")
    ax.set_title(
        f"median |Δz|/z = {100 * med_rel:.1f} %, median |Δ(1/z)| = {med_d:.3f} D\n"
        f"(stack step {abs(step_d):.3f} D = {step_blur_px:.1f} px blur), {100 * ok.mean():.0f} % of px",
        fontsize=13,
    )
    ax.legend(fontsize=11, loc="upper left")
    ax.grid(alpha=0.3)
    fig.suptitle(
        f"Depth from focus: {n} frames, 50 mm f/1.4, focus measure ⟨(∇²G₁*I)²⟩/⟨I⟩² over {window}×{window} px"
    )
    fig.tight_layout()
    return fig


FIGURES = [
    FigureSpec(
        "depth-from-focus",
        "a focus stack, a Laplacian focus measure and the depth of best focus against the depth AOV",
        depth_from_focus,
        series=True,
    ),
]
