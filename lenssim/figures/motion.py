"""Time figures: motion blur under a global shutter, rolling-shutter slant and propeller."""

from __future__ import annotations

import numpy as np

from lenssim.figures._base import OKABE_ITO as C
from lenssim.figures._base import FigureSpec, new_figure, show_image, srgb


def _project_at(res, points, t_s):
    """Pixels of world points seen by the moving camera at time t (its pose from result.time)."""
    from lenssim.camera.motion import camera_pose_at

    g = res.geometry
    rot_wc, centre = camera_pose_at(res.time.camera, g.R.T, g.center_m, t_s)
    pc = (np.atleast_2d(points) - centre) @ rot_wc  # camera frame: R_cw = R_wcᵀ
    uvw = pc @ g.K.T
    return uvw[:, :2] / uvw[:, 2:3]


def motion_blur(ctx):
    """Static, camera pan + drift, and a moving ball; each light's predicted path over the exposure."""
    still = [
        "camera.motion.angular_velocity_deg_s=[0, 0, 0]",
        "camera.motion.velocity_m_s=[0, 0, 0]",
        "objects[5].motion.velocity_m_s=[0, 0, 0]",
    ]
    cases = [("static", still), ("pan 30°/s + drift 1 m/s, ball at 4 m/s", [])]
    renders = [(t, ctx.render("motion_blur.yaml", o)) for t, o in cases]
    loaded = ctx.load("motion_blur.yaml")
    lights = np.array(
        [o.center for o in loaded.scene.objects if o.type == "sphere" and o.emission is not None], float
    )
    T = loaded.scene.camera.exposure_s
    scales = ctx.exposures([r.image for _, r in renders])
    fig, axes = new_figure(1, 2, height_in=4.9)
    for ax, (title, res), s in zip(axes[0], renders, scales, strict=True):
        show_image(ax, srgb(res.image, s), title, pixel_axes=False)
        if not res.time.camera.is_static:
            ts = np.linspace(0, T, 24)
            for p in lights:
                path = np.array([_project_at(res, p, t)[0] for t in ts])
                ax.plot(*path.T, "-", color=C["sky"], lw=1.5)
                ax.plot(*path[0], "o", color=C["sky"], ms=4)
            ax.plot([], [], "-", color=C["sky"], label="predicted path of each light over T")
            ax.legend(loc="lower left", fontsize=11, framealpha=0.85)
        w, h = res.geometry.resolution
        ax.set_xlim(-0.5, w - 0.5)
        ax.set_ylim(h - 0.5, -0.5)
    fig.suptitle(f"Motion blur, global shutter, T = {1000 * T:.1f} ms: near lights streak more (parallax)")
    fig.tight_layout()
    return fig


def rolling_shutter(ctx):
    """A pan under a global and a rolling shutter (slant, with the predicted edges), and a propeller."""
    from lenssim.optics import analytic

    pan = [
        "camera.motion.velocity_m_s=[0, 0, 0]",
        "objects[5].motion.velocity_m_s=[0, 0, 0]",
        "camera.exposure_s=0.001",
        "camera.motion.angular_velocity_deg_s=[0, 300.0, 0]",
    ]
    rolling = pan + ["camera.shutter={type: rolling, readout_s: 0.0333}"]
    g_res = ctx.render("motion_blur.yaml", pan)
    r_res = ctx.render("motion_blur.yaml", rolling)
    # Fewer time slices below final quality (the scene's 384 keep consecutive slices < ½ px apart
    # at 256 px; at draft the blades still show their shape, with steps of a few pixels).
    slices = {"test": ["render.time_slices=8"], "draft": ["render.time_slices=64"]}.get(ctx.quality.name, [])
    prop_r = ctx.render("rolling_shutter.yaml", slices)
    prop_g = ctx.render("rolling_shutter.yaml", slices + ["camera.shutter.type=global"])
    fig, axes = new_figure(1, 4, height_in=3.6)
    readout = 0.0333
    T = 0.001
    edges = np.arange(-2.0, 2.01, 0.5)  # the checkerboard's vertical edges at z = 4.2 (8 m wide, 16 squares)
    for ax, res, title, is_rolling in (
        (axes[0, 0], g_res, "pan, global shutter", False),
        (axes[0, 1], r_res, "pan, rolling shutter", True),
    ):
        s = ctx.exposures([res.image])[0]
        show_image(ax, srgb(res.image, s), title, pixel_axes=False)
        w, h = res.geometry.resolution
        rows = np.arange(h)
        t = (analytic.rolling_shutter_row_start_s(rows, readout, h) if is_rolling else 0 * rows) + T / 2
        for x in edges:
            u = np.array([_project_at(res, [x, 0.0, 4.2], ti)[0, 0] for ti in t[::4]])
            ax.plot(u, rows[::4], "--", color=C["yellow"], lw=1.2)
        ax.set_xlim(-0.5, w - 0.5)
        ax.set_ylim(h - 0.5, -0.5)
    axes[0, 0].plot([], [], "--", color=C["yellow"], label="predicted edges")
    axes[0, 0].legend(loc="lower left", fontsize=11, framealpha=0.85)
    for ax, res, title in (
        (axes[0, 2], prop_g, "propeller, global"),
        (axes[0, 3], prop_r, "propeller, rolling"),
    ):
        show_image(ax, srgb(res.image, ctx.exposures([res.image])[0]), title, pixel_axes=False)
    fig.suptitle("Rolling shutter (readout 33 ms; pan 300°/s): row v sees time t_v = v·readout/H")
    fig.tight_layout()
    return fig


FIGURES = [
    FigureSpec(
        "motion-blur",
        "pan, parallax and a moving ball with each light's predicted path",
        motion_blur,
        series=True,
    ),
    FigureSpec(
        "rolling-shutter",
        "a pan's slant with predicted edges; a propeller, global vs rolling",
        rolling_shutter,
    ),
]
