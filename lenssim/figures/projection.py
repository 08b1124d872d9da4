"""Projection figures: K[R|t] on a render, vanishing points, distortion, fisheye, parallel views."""

from __future__ import annotations

import numpy as np

from lenssim import geometry as pg
from lenssim.figures._base import OKABE_ITO as C
from lenssim.figures._base import FigureSpec, new_figure, show_image, srgb


def _polyline(a, b, n=64):
    return np.linspace(np.asarray(a, float), np.asarray(b, float), n)


def _in_front(geom, pts):
    return geom.depth_m(pts) > 1e-6


def pinhole_projection(ctx):
    """The render with every sphere's K[R|t] projection, its measured centroid and world axes."""
    from lenssim.validation.measure import blob_centroids

    loaded = ctx.load("pinhole_projection.yaml")
    res = ctx.render(loaded)
    g = res.geometry
    spheres = [o for o in loaded.scene.objects if o.type == "sphere"]
    centres = np.array([o.center for o in spheres], float)
    predicted = g.project(centres)
    r_px = max(o.radius for o in spheres) * g.K[0, 0] / float(np.min(g.depth_m(centres)))
    measured = blob_centroids(res.image, predicted, window_px=max(2.0, 2.5 * r_px))
    err = np.hypot(*(measured - predicted).T)
    ctx.measured["centroid_error_px"] = {"max": float(err.max()), "mean": float(err.mean())}
    fig, axes = new_figure(1, 1, height_in=8.6)
    ax = axes[0, 0]
    show_image(ax, srgb(res.image, ctx.exposures([res.image])[0]))
    ax.plot(*predicted.T, "+", color=C["yellow"], ms=14, mew=2, label="K[R|t]·X (predicted)")
    ax.plot(*measured.T, "o", mfc="none", color=C["sky"], ms=10, mew=1.5, label="centroid (measured)")
    origin = np.array([0.2, 0.0, 3.0])
    for axis, colour, name in zip(np.eye(3), (C["vermillion"], C["green"], C["blue"]), "xyz", strict=True):
        seg = g.project(_polyline(origin, origin + 0.4 * axis, 2))
        ax.annotate("", xy=seg[1], xytext=seg[0], arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 3})
        ax.text(*seg[1], f" world {name}", color=colour, fontsize=13, fontweight="bold")
    K = g.K
    ax.plot(K[0, 2], K[1, 2], "x", color=C["orange"], ms=14, mew=3, label="principal point (cx, cy)")
    ax.set_title(
        f"Pinhole K[R|t]: fx = {K[0, 0]:.1f}, fy = {K[1, 1]:.1f}, s = {K[0, 1]:.2f} px; "
        f"centroids within {err.max():.2f} px of the projection"
    )
    ax.legend(loc="lower left", framealpha=0.85)
    fig.tight_layout()
    return fig


def vanishing_points(ctx):
    """Rendered rails with their fitted lines, predicted vanishing points K·R·d and the horizon."""
    from lenssim.validation.projective import strip_lines

    res = ctx.render("vanishing_points.yaml", min_width_px=160)
    g = res.geometry
    h, w = res.image.shape[:2]
    dirs = {"x": [1, 0, 0], "z": [0, 0, 1], "y (posts)": [0, 1, 0]}
    vps = {k: pg.vanishing_point(g.K, g.R, d) for k, d in dirs.items()}
    horizon = pg.horizon_line(g.K, g.R, [0, 1, 0])
    lines = strip_lines(res.image, min_pixels=max(6, w // 40))
    fig, axes = new_figure(1, 1, height_in=8.6)
    ax = axes[0, 0]
    show_image(ax, srgb(res.image, ctx.exposures([res.image])[0]))
    pts = [pg.from_homogeneous(v) for v in vps.values() if not pg.is_at_infinity(v)]
    xs = [p[0] for p in pts] + [-0.5, w - 0.5]
    ys = [p[1] for p in pts] + [-0.5, h - 0.5]
    pad = 0.05 * w
    xlim = (min(xs) - pad, max(xs) + pad)
    ylim = (max(ys) + pad, min(ys) - pad)
    uu = np.array(xlim)
    colours = {"x": C["vermillion"], "z": C["blue"], "y (posts)": C["green"]}
    groups = {k: [] for k in vps}
    for line in lines:
        dist = {
            k: abs(pg.line_distance_px(line, [pg.from_homogeneous(v)])[0])
            for k, v in vps.items()
            if not pg.is_at_infinity(v)
        }
        best = min(dist, key=dist.get)
        if dist[best] < 0.02 * w:  # crossing strips merge into one region: not a rail's line
            groups[best].append(line)
    ctx.measured["vanishing_point_error_px"] = {}
    for k, v in vps.items():
        col = colours[k]
        for line in groups[k]:
            a, b, c = line
            if abs(b) > abs(a):
                ax.plot(uu, -(a * uu + c) / b, "-", color=col, lw=1, alpha=0.8)
            else:
                vv = np.array(ylim)
                ax.plot(-(b * vv + c) / a, vv, "-", color=col, lw=1, alpha=0.8)
        if pg.is_at_infinity(v):
            continue
        p = pg.from_homogeneous(v)
        ax.plot(*p, "*", color=col, ms=22, mec="black", label=f"K·R·d, d = world {k}")
        if len(groups[k]) >= 2:
            m = pg.from_homogeneous(pg.intersect_lines(groups[k]))
            ctx.measured["vanishing_point_error_px"][k] = float(np.hypot(*(m - p)))
            ax.plot(*m, "o", mfc="none", mec=col, ms=16, mew=2)
    a, b, c = horizon
    ax.plot(uu, -(a * uu + c) / b, "--", color=C["orange"], lw=2.5, label="horizon K⁻ᵀ·R·n (ground)")
    ax.plot([], [], "o", mfc="none", mec="gray", ms=12, mew=2, label="intersection of fitted lines")
    ax.set_xlim(xlim)
    ax.set_ylim(ylim)
    ax.set_title("Vanishing points: fitted rail lines meet at the predicted K·R·d")
    ax.legend(loc="lower left", framealpha=0.85, fontsize=12)
    fig.tight_layout()
    return fig


def lens_distortion(ctx):
    """Barrel, none and pincushion (Brown–Conrady) with the model's image of the four lines."""
    cases = [
        ("barrel k1 = −0.28, k2 = 0.07", []),
        ("no distortion", ["camera.distortion.k1=0.0", "camera.distortion.k2=0.0"]),
        ("pincushion k1 = +0.18", ["camera.distortion.k1=0.18", "camera.distortion.k2=0.0"]),
    ]
    renders = [(t, ctx.render("lens_distortion.yaml", o)) for t, o in cases]
    scales = ctx.exposures([r.image for _, r in renders])
    fig, axes = new_figure(1, 3, height_in=3.9)
    for ax, (title, res), s in zip(axes[0], renders, scales, strict=True):
        g = res.geometry
        show_image(ax, srgb(res.image, s), title)
        for a, b in (
            ([-2, -0.75, 1.99], [2, -0.75, 1.99]),
            ([-2, 0.75, 1.99], [2, 0.75, 1.99]),
            ([-1.2, -1.5, 1.99], [-1.2, 1.5, 1.99]),
            ([1.2, -1.5, 1.99], [1.2, 1.5, 1.99]),
        ):
            ax.plot(*g.project(_polyline(a, b, 200)).T, "--", color=C["yellow"], lw=1.5)
        w, h = g.resolution
        ax.set_xlim(-0.5, w - 0.5)
        ax.set_ylim(h - 0.5, -0.5)
    axes[0, 0].plot([], [], "--", color=C["yellow"], label="model (OpenCV projectPoints form)")
    axes[0, 0].legend(loc="lower left", fontsize=11, framealpha=0.85)
    fig.suptitle("Lens distortion: straight lines through the Brown–Conrady model")
    fig.tight_layout()
    return fig


def fisheye(ctx):
    """A fisheye room with the model's image circle and room edges; r(θ) against other mappings."""
    from lenssim.optics import analytic

    res = ctx.render("fisheye.yaml")
    g = res.geometry
    fig, axes = new_figure(1, 2, height_in=6.2, width_ratios=[1, 1.1])
    ax = axes[0, 0]
    show_image(ax, srgb(res.image, ctx.exposures([res.image])[0]), "render with predicted room edges")
    k = g.fisheye
    r90 = float(analytic.fisheye_distort_angle(np.pi / 2, k)) * g.K[0, 0]
    t = np.linspace(0, 2 * np.pi, 361)
    ax.plot(
        g.K[0, 2] + r90 * np.cos(t),
        g.K[1, 2] + r90 * np.sin(t),
        ":",
        color=C["orange"],
        lw=2,
        label="image circle θ = 90°",
    )
    corners = np.array([[x, y, z] for x in (-2, 2) for y in (-1, 1) for z in (-2, 2)], float)
    for i in range(8):
        for j in range(i + 1, 8):
            if np.sum(corners[i] != corners[j]) != 1:
                continue
            pts = _polyline(corners[i], corners[j], 300)
            pc = g.world_to_camera(pts)
            theta = np.arctan2(np.hypot(pc[:, 0], pc[:, 1]), pc[:, 2])
            uv = g.project(pts)
            uv[theta > np.radians(89.5)] = np.nan
            ax.plot(*uv.T, "-", color=C["yellow"], lw=1.2)
    ax.plot([], [], "-", color=C["yellow"], label="room edges, Kannala–Brandt model")
    w, h = g.resolution
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.legend(loc="lower center", fontsize=11, framealpha=0.85)
    ax = axes[0, 1]
    theta = np.linspace(0, np.radians(89), 200)
    f = g.K[0, 0]
    ax.plot(np.degrees(theta), f * theta, label="equidistant r = f·θ")
    ax.plot(np.degrees(theta), f * analytic.fisheye_distort_angle(theta, k), label="this lens: f·θ_d(θ)")
    ax.plot(np.degrees(theta), f * np.tan(theta), label="pinhole r = f·tan θ")
    ax.plot(np.degrees(theta), 2 * f * np.sin(theta / 2), label="equisolid r = 2f·sin(θ/2)")
    ax.set_ylim(0, 1.3 * r90)
    ax.set_xlabel("field angle θ (°)")
    ax.set_ylabel("image radius r (px)")
    ax.set_title("radial mappings")
    ax.legend(fontsize=12)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def perspective_vs_orthographic(ctx):
    """Orthographic, weak perspective and pinhole views of one scene, and a dolly zoom."""
    base = ctx.load("orthographic_vs_perspective.yaml")
    w = base.scene.camera.sensor.resolution[0]
    width_mm = base.scene.camera.sensor.width_mm
    z0 = 5.0
    # Weak perspective at Z₀ and the pinhole share fx with the orthographic view at Z₀:
    # fx = W·Z₀/view_width (so the plane Z = Z₀ has the same scale in all three).
    fx = w * z0 / base.scene.camera.view_width_m
    focal_mm = fx * width_mm / w
    cases = [
        ("orthographic", []),
        (
            f"weak perspective, Z₀ = {z0:g} m",
            [
                "camera.model=weak_perspective",
                f"camera.reference_depth_m={z0}",
                "camera.view_width_m=null",
                f"camera.focal_length_mm={focal_mm}",
            ],
        ),
        (
            "perspective (pinhole)",
            ["camera.model=pinhole", "camera.view_width_m=null", f"camera.focal_length_mm={focal_mm}"],
        ),
    ]
    # Dolly zoom: the pinhole moves along the line from the subject (the second cube) through its
    # position, by k, with the focal length × k: the subject keeps its image size, the rest does not.
    cam = base.scene.camera
    subject = np.array([-0.8, 0.3, 3.5])
    p0 = np.array(cam.pose.position, float)
    look = list(cam.pose.look_at)
    for k in (0.6, 2.0):
        p = subject + k * (p0 - subject)
        cases.append(
            (
                f"dolly zoom ×{k:g}: f = {focal_mm * k:.1f} mm",
                [
                    "camera.model=pinhole",
                    "camera.view_width_m=null",
                    f"camera.focal_length_mm={focal_mm * k}",
                    f"camera.pose={{position: [{p[0]}, {p[1]}, {p[2]}], look_at: {look}, up: [0, -1, 0]}}",
                ],
            )
        )
    renders = [(t, ctx.render("orthographic_vs_perspective.yaml", o)) for t, o in cases]
    scales = ctx.exposures([r.image for _, r in renders])
    fig, axes = new_figure(2, 3, height_in=7.6)
    panels = [axes[0, 0], axes[0, 1], axes[0, 2], axes[1, 0], axes[1, 2]]
    order = [0, 1, 2, 3, 4]
    axes[1, 1].set_visible(False)
    # the unzoomed pinhole goes in the middle of the dolly row too
    dolly_mid = fig.add_subplot(2, 3, 5)
    panels_all = panels[:3] + [panels[3], dolly_mid, panels[4]]
    items = [renders[i] for i in order[:3]] + [renders[3], renders[2], renders[4]]
    item_scales = [scales[i] for i in order[:3]] + [scales[3], scales[2], scales[4]]
    cube = subject + 0.2 * np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    for j, (ax, (title, res), s) in enumerate(zip(panels_all, items, item_scales, strict=True)):
        g = res.geometry
        show_image(
            ax,
            srgb(res.image, s),
            "dolly zoom ×1 (the pinhole above)" if j == 4 else title,
            pixel_axes=j in (0, 3),
        )
        for x in (0.3, 0.9):
            ax.plot(*g.project(_polyline([x, 0.47, 1.0], [x, 0.47, 9.0], 50)).T, "--", color=C["sky"], lw=1.5)
        if j >= 3:
            uv = g.project(cube)
            ax.plot(*uv.T, "s", color=C["orange"], ms=4)
            ctx.measured.setdefault("subject_width_px", {})[title] = float(np.ptp(uv[:, 0]))
        ww, hh = g.resolution
        ax.set_xlim(-0.5, ww - 0.5)
        ax.set_ylim(hh - 0.5, -0.5)
    axes[0, 0].plot([], [], "--", color=C["sky"], label="rails, model projection")
    axes[0, 0].legend(loc="lower left", fontsize=11, framealpha=0.85)
    axes[1, 0].plot([], [], "s", color=C["orange"], ms=4, label="subject cube's corners, K[R|t]")
    axes[1, 0].legend(loc="lower left", fontsize=11, framealpha=0.85)
    fig.suptitle("Parallel rails stay parallel without perspective division; a dolly zoom keeps the subject")
    fig.tight_layout()
    return fig


def _sphere_grid(loaded):
    return np.array([o.center for o in loaded.scene.objects if o.type == "sphere"], float)


def intrinsics(ctx):
    """One scene through four K: square pixels centred, fx ≠ fy, off-centre principal point, skew."""
    base = ctx.load(
        "pinhole_projection.yaml", ["camera.pose.R=[[1,0,0],[0,1,0],[0,0,1]]", "camera.pose.t=[-0.2,0,0]"]
    )
    w, h = ctx.load("pinhole_projection.yaml", min_width_px=10**6).scene.camera.sensor.resolution
    cx, cy = (w - 1) / 2, (h - 1) / 2
    cases = [
        ("fx = fy = 620 px, centred", dict(fx=620.0, fy=620.0, cx=cx, cy=cy, skew=0.0)),
        ("fx = 620, fy = 450 px", dict(fx=620.0, fy=450.0, cx=cx, cy=cy, skew=0.0)),
        ("(cx, cy) moved by (+90, −60) px", dict(fx=620.0, fy=620.0, cx=cx + 90, cy=cy - 60, skew=0.0)),
        ("skew s = 150 px", dict(fx=620.0, fy=620.0, cx=cx, cy=cy, skew=150.0)),
    ]
    pose = ["camera.pose.R=[[1,0,0],[0,1,0],[0,0,1]]", "camera.pose.t=[-0.2,0,0]"]
    renders = []
    for title, k in cases:
        over = pose + [f"camera.intrinsics.{key}={val}" for key, val in k.items()]
        renders.append((title, ctx.render("pinhole_projection.yaml", over)))
    pts = _sphere_grid(base)
    scales = ctx.exposures([r.image for _, r in renders])
    fig, axes = new_figure(2, 2, height_in=7.6)
    for ax, (title, res), s in zip(axes.ravel(), renders, scales, strict=True):
        g = res.geometry
        show_image(ax, srgb(res.image, s), title, pixel_axes=False)
        uv = g.project(pts)
        ax.plot(*uv.T, "+", color=C["yellow"], ms=11, mew=2)
        ax.plot(g.K[0, 2], g.K[1, 2], "x", color=C["orange"], ms=14, mew=3)
        ww, hh = g.resolution
        ax.set_xlim(-0.5, ww - 0.5)
        ax.set_ylim(hh - 0.5, -0.5)
    axes[0, 0].plot([], [], "+", color=C["yellow"], ms=11, mew=2, label="K·[R|t]·X of each sphere")
    axes[0, 0].plot([], [], "x", color=C["orange"], ms=12, mew=3, label="principal point")
    axes[0, 0].legend(loc="lower left", fontsize=11, framealpha=0.85)
    fig.suptitle(
        "Intrinsics K = [[fx, s, cx], [0, fy, cy], [0, 0, 1]] (pixels at the scene's full resolution)"
    )
    fig.tight_layout()
    return fig


def homography(ctx):
    """A tilted target, the homography from its four rendered corners, the rectified view."""
    from lenssim.calibration import homography_dlt
    from lenssim.validation.projective import psnr_db, quad_corners, quad_mask, warp_homography

    fronto_pose = "camera.pose={position: [0, 0, -1.0], look_at: [0, 0, 0], up: [0, -1, 0]}"
    tilted = ctx.render("homography.yaml", min_width_px=160)
    fronto = ctx.render("homography.yaml", [fronto_pose], min_width_px=160)
    c_t, c_f = quad_corners(tilted.image), quad_corners(fronto.image)
    H = homography_dlt(c_t, c_f)
    shape = fronto.image.shape[:2]
    rectified = warp_homography(tilted.image, H, shape)
    inset = max(1.0, 4.0 * shape[1] / 640)
    mask = quad_mask(shape, c_f, inset)
    psnr = psnr_db(rectified, fronto.image, mask)
    before = psnr_db(tilted.image, fronto.image, mask)
    ctx.measured["psnr_db"] = {"rectified": psnr, "unrectified": before}
    s = ctx.exposures([fronto.image])[0]
    fig, axes = new_figure(1, 3, height_in=3.9)
    show_image(axes[0, 0], srgb(tilted.image, s), f"tilted view (PSNR {before:.1f} dB)", pixel_axes=False)
    loop = np.vstack([c_t, c_t[:1]])
    axes[0, 0].plot(*loop.T, "o-", color=C["orange"], ms=7, lw=1.5, label="corners found")
    axes[0, 0].legend(loc="lower left", fontsize=11)
    show_image(axes[0, 1], srgb(rectified, s), f"rectified with H (PSNR {psnr:.1f} dB)", pixel_axes=False)
    show_image(axes[0, 2], srgb(fronto.image, s), "fronto-parallel render (reference)", pixel_axes=False)
    loop = np.vstack([c_f, c_f[:1]])
    for ax in axes[0, 1:]:
        ax.plot(*loop.T, "--", color=C["sky"], lw=1.2)
    fig.suptitle(
        "Homography from four corners (normalised DLT): PSNR inside the target against the reference"
    )
    fig.tight_layout()
    return fig


def focal_length_fov(ctx):
    """Field of view against focal length (36 mm sensor, focus breathing), with renders."""
    from lenssim.optics import analytic

    focals = [24.0, 50.0, 135.0]
    renders = [
        (f, ctx.render("depth_of_field.yaml", [f"camera.focal_length_mm={f}", "camera.f_number=16"]))
        for f in focals
    ]
    scales = ctx.exposures([r.image for _, r in renders])
    fig = new_figure(1, 1, height_in=7.0)[0]
    fig.clear()
    gs = fig.add_gridspec(2, 3, height_ratios=[1, 1.2])
    for j, ((f, res), s) in enumerate(zip(renders, scales, strict=True)):
        ax = fig.add_subplot(gs[0, j])
        fx, fy = res.geometry.fov_deg
        show_image(ax, srgb(res.image, s), f"f = {f:g} mm: {fx:.1f}° × {fy:.1f}°", pixel_axes=False)
    ax = fig.add_subplot(gs[1, :])
    f = np.geomspace(10, 400, 300)
    loaded = ctx.load("depth_of_field.yaml")
    w_mm = loaded.scene.camera.sensor.width_mm
    S = loaded.scene.camera.focus_distance_m
    ax.semilogx(
        f,
        analytic.fov_deg(w_mm, f),
        "--",
        color=C["black"],
        label=f"2·atan(w/2f), focus at ∞, w = {w_mm:g} mm",
    )
    ax.semilogx(
        f[f < 0.5 * S * 1000],
        analytic.fov_deg(w_mm, analytic.image_distance_mm(f[f < 0.5 * S * 1000], S)),
        "-",
        color=C["blue"],
        label=f"2·atan(w/2v), focused at {S:g} m (focus breathing)",
    )
    ax.semilogx(
        focals,
        [r.geometry.fov_deg[0] for _, r in renders],
        "o",
        color=C["vermillion"],
        ms=10,
        label="the renders above",
    )
    ax.set_xlabel("focal length f (mm)")
    ax.set_ylabel("horizontal field of view (°)")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.suptitle("Focal length and field of view")
    fig.tight_layout()
    return fig


def calibration(ctx):
    """Zhang's calibration on rendered views: detected corners, true against estimated K and k1."""
    from lenssim.calibration import calibrate_scene

    q = ctx.quality.name
    n_views = {"test": 5, "draft": 10}.get(q, 16)
    loaded = ctx.load("calibration_checkerboard.yaml", min_width_px=320)
    result = calibrate_scene(loaded, n_views=n_views, seed=0)
    ctx.records.append(
        {
            "source": str(loaded.source),
            "overrides": ctx._applied.get(id(loaded), []),
            "views": n_views,
            "scene": loaded.resolved(),
        }
    )
    ctx.measured["calibration"] = {"errors": result.errors, "rms_px": result.rms_px}
    shown = [i for i, c in enumerate(result.corners) if c is not None][:3]
    fig = new_figure(1, 1, height_in=6.4)[0]
    fig.clear()
    gs = fig.add_gridspec(2, 3, height_ratios=[1, 0.9])
    for j, i in enumerate(shown):
        ax = fig.add_subplot(gs[0, j])
        img = result.images[i]
        show_image(ax, srgb(img, ctx.exposures([img])[0]), f"view {i + 1}", pixel_axes=False)
        c = np.asarray(result.corners[i]).reshape(-1, 2)
        ax.plot(c[:, 0], c[:, 1], "+", color=C["orange"], ms=7, mew=1.5)
    ax = fig.add_subplot(gs[1, :2])
    e = result.errors
    names = ["fx", "fy"]
    vals = [100 * e["fx_rel"], 100 * e["fy_rel"]]
    ax.barh(names, vals, color=C["blue"])
    ax.axvline(0, color=C["black"], lw=1)
    ax.set_xlabel("estimated − true (% of the true focal length)")
    lim = max(0.1, 1.3 * max(abs(v) for v in vals))
    ax.set_xlim(-lim, lim)
    ax2 = fig.add_subplot(gs[1, 2])
    ax2.axis("off")
    K, Kt = result.K, result.K_true
    rows = [
        ("fx", Kt[0, 0], K[0, 0]),
        ("fy", Kt[1, 1], K[1, 1]),
        ("cx", Kt[0, 2], K[0, 2]),
        ("cy", Kt[1, 2], K[1, 2]),
        ("k1", result.dist_true[0], result.dist[0]),
    ]
    table = ax2.table(
        cellText=[[n, f"{t:.3f}", f"{m:.3f}"] for n, t, m in rows],
        colLabels=["", "true", "estimated"],
        loc="center",
        cellLoc="right",
    )
    table.auto_set_font_size(False)
    table.set_fontsize(13)
    table.scale(1, 1.5)
    ax2.set_title(f"RMS reprojection {result.rms_px:.3f} px", fontsize=13)
    fig.suptitle(
        f"Calibration (OpenCV calibrateCamera) on {n_views} rendered views: corners found, K recovered"
    )
    fig.tight_layout()
    return fig


def _frustum_world(g, depth_m):
    """Camera centre and the four image corners' rays out to ``depth_m`` (world, 5×3)."""
    w, h = g.resolution
    corners = np.array(
        [[-0.5, -0.5, 1], [w - 0.5, -0.5, 1], [w - 0.5, h - 0.5, 1], [-0.5, h - 0.5, 1]], float
    )
    rays = corners @ np.linalg.inv(g.K).T  # camera frame, z = 1
    pts_cam = rays * depth_m
    return np.vstack([g.center_m, (pts_cam - g.t) @ g.R])  # X_w = Rᵀ(X_c − t)


def _draw_camera(ax, g_view, g_other, colour, depth_m, label):
    """The other camera's frustum and axes, projected by ``g_view`` (clipped to points in front)."""
    f = _frustum_world(g_other, depth_m)
    segs = [(0, 1), (0, 2), (0, 3), (0, 4), (1, 2), (2, 3), (3, 4), (4, 1)]
    for a, b in segs:
        pts = _polyline(f[a], f[b], 40)
        pts = pts[_in_front(g_view, pts)]
        if len(pts) > 1:
            ax.plot(*g_view.project(pts).T, "-", color=colour, lw=1.8)
    ax.plot([], [], "-", color=colour, label=label)
    c = g_other.center_m
    for axis, col, name in zip(g_other.R, (C["vermillion"], C["green"], C["blue"]), "xyz", strict=True):
        pts = _polyline(c, c + 0.25 * axis, 2)
        if np.all(_in_front(g_view, pts)):
            uv = g_view.project(pts)
            ax.annotate("", xy=uv[1], xytext=uv[0], arrowprops={"arrowstyle": "-|>", "color": col, "lw": 2.5})
            ax.text(*uv[1], f" {name}", color=col, fontsize=12, fontweight="bold")


def world_camera_frames(ctx):
    """Two cameras of one scene: each view with the other's frustum and axes; a 3D sketch of both."""
    # B stands to the side and looks between A and the spheres, wide enough (fx = 300 px) to see both
    cam_b = [
        "camera.pose={position: [2.8, -1.0, 2.6], look_at: [0.1, 0.0, 1.4], up: [0, -1, 0]}",
        "camera.intrinsics={fx: 300.0, fy: 300.0, cx: 319.5, cy: 239.5, skew: 0.0}",
    ]
    res_a = ctx.render("pinhole_projection.yaml")
    res_b = ctx.render("pinhole_projection.yaml", cam_b)
    ga, gb = res_a.geometry, res_b.geometry
    scales = ctx.exposures([res_a.image, res_b.image])
    fig = new_figure(1, 1, height_in=4.6)[0]
    fig.clear()
    gs = fig.add_gridspec(1, 3, width_ratios=[1, 1, 0.9])
    for j, (res, g, other, col, title, lab) in enumerate(
        (
            (res_a, ga, gb, C["sky"], "camera A (OpenCV R, t)", "camera B's frustum (1 m deep)"),
            (res_b, gb, ga, C["orange"], "camera B (look-at pose)", "camera A's frustum (1 m deep)"),
        )
    ):
        ax = fig.add_subplot(gs[0, j])
        show_image(ax, srgb(res.image, scales[j]), title, pixel_axes=False)
        _draw_camera(ax, g, other, col, 1.0, lab)
        w, h = g.resolution
        ax.set_xlim(-0.5, w - 0.5)
        ax.set_ylim(h - 0.5, -0.5)
        ax.legend(loc="lower left", fontsize=11, framealpha=0.85)
    ax = fig.add_subplot(gs[0, 2], projection="3d")
    loaded = ctx.load("pinhole_projection.yaml")
    pts = _sphere_grid(loaded)
    # plotted as (x, z, −y) so that world "up" (−y) is up in the sketch
    ax.scatter(pts[:, 0], pts[:, 2], -pts[:, 1], s=8, color=C["black"])
    for g, col, name in ((ga, C["orange"], "A"), (gb, C["sky"], "B")):
        f = _frustum_world(g, 1.0)
        for a, b in ((0, 1), (0, 2), (0, 3), (0, 4), (1, 2), (2, 3), (3, 4), (4, 1)):
            ax.plot(*np.array([f[a], f[b]])[:, [0, 2, 1]].T * np.array([[1], [1], [-1]]), color=col, lw=1.5)
        ax.text(f[0, 0], f[0, 2], -f[0, 1], f" {name}", color=col, fontsize=13, fontweight="bold")
    for axis, col, name in zip(np.eye(3), (C["vermillion"], C["green"], C["blue"]), "xyz", strict=True):
        e = 0.5 * axis
        ax.plot([0, e[0]], [0, e[2]], [0, -e[1]], color=col, lw=2.5)
        ax.text(e[0], e[2], -e[1], f"world {name}", color=col, fontsize=11)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_zlabel("−y (m)")
    ax.set_title("world frame, both cameras")
    fig.suptitle("World and camera frames: X_cam = R·X_world + t; each camera drawn into the other's view")
    fig.subplots_adjust(left=0.02, right=0.96, top=0.86, bottom=0.06, wspace=0.12)
    return fig


def _stereo_scene(x_m, w, spp):
    depths = [1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.5, 8.0]
    xs = np.linspace(-0.5, 0.5, len(depths))
    objects = [
        {
            "type": "sphere",
            "center": [float(x * d / 2.0), float(0.09 * d * np.sin(2.1 * i)), d],
            "radius": 0.015 * d,
            "emission": 20.0,
        }
        for i, (x, d) in enumerate(zip(xs, depths, strict=True))
    ]
    objects.append(
        {
            "type": "rectangle",
            "center": [0, 0, 12.0],
            "size": [20, 12],
            "normal": [0, 0, -1],
            "reflectance": 0.25,
        }
    )
    return (
        {
            "name": "stereo",
            "render": {"spp": spp, "seed": 0, "integrator": "direct"},
            "camera": {
                "model": "pinhole",
                "sensor": {"width_mm": 6.4, "resolution": [w, w * 2 // 3]},
                "focal_length_mm": 4.0,
                "pose": {"position": [x_m, 0, 0], "look_at": [x_m, 0, 1], "up": [0, -1, 0]},
            },
            "objects": objects,
            "lights": [{"type": "constant", "radiance": 0.3}],
        },
        np.array([o["center"] for o in objects[:-1]]),
        np.array(depths),
    )


def stereo_disparity(ctx):
    """A rectified stereo pair: disparity of each light against f·B/Z (pinholes, baseline 10 cm)."""
    from lenssim.validation.measure import blob_centroids

    baseline = 0.10
    w = {"test": 96, "draft": 320}.get(ctx.quality.name, 640)
    spp = {"test": 4, "draft": 16}.get(ctx.quality.name, 64)
    left_s, pts, depths = _stereo_scene(0.0, w, spp)
    right_s, _, _ = _stereo_scene(baseline, w, spp)
    left, right = ctx.render(left_s), ctx.render(right_s)
    gl, gr = left.geometry, right.geometry
    pl, pr = gl.project(pts), gr.project(pts)
    win = max(2.0, 3 * 0.012 * gl.K[0, 0])
    ml = blob_centroids(left.image, pl, window_px=win)
    mr = blob_centroids(right.image, pr, window_px=win)
    d_meas = ml[:, 0] - mr[:, 0]
    ctx.measured["disparity_px"] = {f"{z:g}m": float(d) for z, d in zip(depths, d_meas, strict=True)}
    fig = new_figure(1, 1, height_in=5.0)[0]
    fig.clear()
    gs = fig.add_gridspec(1, 2, width_ratios=[1, 1.1])
    ax = fig.add_subplot(gs[0, 0])
    s = ctx.exposures([left.image, right.image])[0]
    a, b = srgb(left.image, s), srgb(right.image, s)
    anaglyph = np.stack([a[..., 0], b[..., 1], b[..., 2]], -1)  # red: left eye, cyan: right eye
    show_image(ax, anaglyph, "anaglyph: red = left, cyan = right", pixel_axes=True)
    ax = fig.add_subplot(gs[0, 1])
    z = np.linspace(1.2, 9, 200)
    fx = gl.K[0, 0]
    # the prediction along the depth axis: both cameras' own projections of points (0, 0, Z),
    # which for a rectified pair is d = f·B/Z
    axis_pts = np.stack([0 * z, 0 * z, z], -1)
    ax.plot(
        z,
        gl.project(axis_pts)[:, 0] - gr.project(axis_pts)[:, 0],
        "-",
        color=C["blue"],
        label=f"d = f·B/Z (f = {fx:.0f} px, B = {100 * baseline:g} cm)",
    )
    ax.plot(depths, pl[:, 0] - pr[:, 0], "+", color=C["black"], ms=12, mew=2, label="K[R|t] of both cameras")
    ax.plot(
        depths, d_meas, "o", color=C["vermillion"], mfc="white", mew=2, ms=9, label="centroids, left − right"
    )
    ax.set_xlabel("depth Z (m)")
    ax.set_ylabel("disparity u_L − u_R (px)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.suptitle("Stereo disparity of a rectified pair: depth from d = f·B/Z")
    fig.tight_layout()
    return fig


FIGURES = [
    FigureSpec(
        "pinhole-projection",
        "K[R|t]-projected sphere centres and world axes on a pinhole render",
        pinhole_projection,
    ),
    FigureSpec(
        "vanishing-points",
        "fitted rail lines, predicted vanishing points K·R·d and horizon",
        vanishing_points,
    ),
    FigureSpec(
        "lens-distortion",
        "barrel / none / pincushion with the model's image of straight lines",
        lens_distortion,
        series=True,
    ),
    FigureSpec("fisheye", "fisheye render with predicted image circle and edges; r(θ) mappings", fisheye),
    FigureSpec(
        "intrinsics",
        "fx ≠ fy, principal point and skew on one scene, with K·[R|t] overlays",
        intrinsics,
        series=True,
    ),
    FigureSpec(
        "homography", "a tilted target rectified with the homography from four corners, PSNR", homography
    ),
    FigureSpec(
        "focal-length-fov", "field of view against focal length, with renders", focal_length_fov, series=True
    ),
    FigureSpec(
        "perspective-vs-orthographic",
        "orthographic, weak perspective and pinhole of one scene; a dolly zoom",
        perspective_vs_orthographic,
        series=True,
    ),
    FigureSpec("calibration", "detected corners on rendered views, true vs estimated K", calibration),
    FigureSpec(
        "world-camera-frames",
        "a second camera's frustum and axes drawn into the scene",
        world_camera_frames,
        series=True,
    ),
    FigureSpec(
        "stereo-disparity",
        "a rectified pair's disparity against f·B/Z, measured on centroids",
        stereo_disparity,
        series=True,
    ),
]
