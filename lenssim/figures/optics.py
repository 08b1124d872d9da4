"""Optics figures: f-stops, focus, blur, depth of field, exposure, vignetting, bokeh, pinholes."""

from __future__ import annotations

import numpy as np

from lenssim.figures._base import FIGURE_SAMPLER, SCENES, FigureSpec, new_figure, show_image, srgb
from lenssim.figures._base import OKABE_ITO as C
from lenssim.units import MM_PER_M

F_STOPS = [1.4, 2.0, 2.8, 4.0, 5.6, 8.0, 11.0, 16.0]


def _series(values, n):
    """At most ``n`` of ``values``, evenly spread, first and last kept."""
    if len(values) <= n:
        return list(values)
    idx = np.round(np.linspace(0, len(values) - 1, n)).astype(int)
    return [values[i] for i in idx]


def _scene_data(name):
    import yaml

    with open(SCENES / name) as fh:
        return yaml.safe_load(fh)


def _centre_band(lum, block):
    """Block means of a band ``block`` rows high through the image centre (1 × W//block)."""
    from lenssim.validation.measure import block_means

    h = lum.shape[0]
    top = max(0, (h - block) // 2)
    return block_means(lum[top : top + block], block)[0], top + (block - 1) / 2


def aperture_sweep(ctx):
    """One scene across f-stops at one shared exposure; centre irradiance against sin²α."""
    from lenssim.optics import analytic
    from lenssim.validation.measure import block_means, luminance

    stops = _series(F_STOPS[1:], ctx.quality.series)
    renders = [ctx.render("aperture_exposure.yaml", [f"camera.f_number={n}"]) for n in stops]
    images = [r.image for r in renders]
    scales = ctx.exposures(images)
    n = len(stops)
    fig = new_figure(1, 1, height_in=7.2)[0]
    fig.clear()
    gs = fig.add_gridspec(2, n, height_ratios=[1, 1.25])
    measured, predicted = [], []
    for i, (res, s, N) in enumerate(zip(renders, scales, stops, strict=True)):
        ax = fig.add_subplot(gs[0, i])
        show_image(ax, srgb(res.image, s), f"f/{N:g}", pixel_axes=False)
        g = res.geometry
        lum = luminance(res.image)
        h, w = lum.shape
        b = max(2, min(h, w) // 8)  # the in-focus checker at the centre, a few squares wide
        blocks = block_means(lum[(h - b) // 2 : (h + b) // 2, (w - b) // 2 : (w + b) // 2], b)
        measured.append(float(blocks[0, 0]))
        predicted.append(float(analytic.on_axis_irradiance(1.0, g.aperture_radius_mm, g.image_distance_mm)))
    measured, predicted = np.array(measured), np.array(predicted)
    ax = fig.add_subplot(gs[1, :])
    ratio_m = measured / measured[0]
    ratio_p = predicted / predicted[0]
    ax.semilogy(stops, ratio_p, "-", color=C["blue"], label="exact πL·sin²α (analytic), relative")
    ax.semilogy(
        stops,
        (np.array(stops[0]) / np.array(stops)) ** 2,
        ":",
        color=C["black"],
        label="(N₀/N)², one stop = ½",
    )
    ax.semilogy(stops, ratio_m, "o", color=C["vermillion"], ms=9, label="render: centre block mean")
    ax.set_xscale("log", base=2)
    ax.set_xticks(stops, [f"f/{N:g}" for N in stops])
    ax.minorticks_off()
    ax.set_xlabel("f-number N")
    ax.set_ylabel(f"irradiance / irradiance at f/{stops[0]:g}")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    exposure = (
        "one shared display exposure" if ctx.png_exposure == "shared" else f"exposure {ctx.png_exposure}"
    )
    fig.suptitle(f"Aperture sweep (50 mm, focus 3 m), {exposure}: depth of field grows, light falls")
    ctx.measured["relative_irradiance"] = {f"f/{N:g}": float(m) for N, m in zip(stops, ratio_m, strict=True)}
    fig.tight_layout()
    return fig


def focus_sweep(ctx):
    """The depth-of-field scene focused near, mid and far, with each sphere's predicted blur disc."""
    focus = [1.3, 2.0, 4.0]
    renders = [(S, ctx.render("depth_of_field.yaml", [f"camera.focus_distance_m={S}"])) for S in focus]
    scales = ctx.exposures([r.image for _, r in renders])
    fig, axes = new_figure(1, len(renders), height_in=3.9)
    loaded = ctx.load("depth_of_field.yaml")
    spheres = [o for o in loaded.scene.objects if o.type == "sphere"]
    centres = np.array([o.center for o in spheres], float)
    for ax, (S, res), s in zip(axes[0], renders, scales, strict=True):
        g = res.geometry
        show_image(ax, srgb(res.image, s), f"focused at {S:g} m", pixel_axes=False)
        uv = g.project(centres)
        c_px = g.coc_px(g.depth_m(centres))
        t = np.linspace(0, 2 * np.pi, 90)
        for (u, v), c, o in zip(uv, c_px, spheres, strict=True):
            ax.plot(u + c / 2 * np.cos(t), v + c / 2 * np.sin(t), "-", color=C["yellow"], lw=1.3)
            ax.text(u, v - c / 2 - 2, f"{c:.1f} px", color=C["yellow"], ha="center", va="bottom", fontsize=12)
            if o.name:
                ctx.measured.setdefault(f"coc_px_{o.name}", {})[f"{S:g}m"] = float(c)
    axes[0, 0].plot([], [], "-", color=C["yellow"], label="predicted blur disc c/pitch")
    axes[0, 0].legend(loc="lower left", fontsize=11, framealpha=0.85)
    fig.suptitle("Focus sweep (50 mm f/2): each sphere's circle of confusion c = A·v₁·|1/S₁ − 1/S₂|")
    fig.tight_layout()
    return fig


def _edge_scene(depth_m, w, h, spp, focal=50.0, n=2.0, focus=2.0, pitch_mm=0.02):
    return {
        "name": "coc_edge",
        "render": {"spp": spp, "seed": 5, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            "sensor": {"width_mm": 200 * pitch_mm, "resolution": [w, h]},
            "focal_length_mm": focal,
            "f_number": n,
            "focus_distance_m": focus,
            "radiometry": "radiance",
        },
        "objects": [
            {
                "type": "rectangle",
                "center": [2.0, 0.0, depth_m],
                "size": [4.0, 4.0],
                "normal": [0, 0, -1],
                "emission": 1.0,
            }
        ],
    }


def coc_vs_depth(ctx):
    """Circle of confusion against depth: thin-lens curve, blur fitted on rendered edges."""
    from lenssim.optics import analytic
    from lenssim.validation.measure import edge_profile, fit_edge_blur_px

    focal, focus = 50.0, 2.0
    q = ctx.quality
    w = 200 if q.name != "test" else 100
    spp = {"test": 16, "draft": 64}.get(q.name, 256)
    depths = _series([1.2, 1.5, 1.75, 2.5, 3.0, 4.0, 6.0], q.series + 1)
    fig, axes = new_figure(1, 1, height_in=6.4)
    ax = axes[0, 0]
    z = np.linspace(0.8, 8.0, 400)
    pitch_mm = 0.02 * 200 / w
    colours = [C["blue"], C["vermillion"]]
    for n, col in zip((2.0, 8.0), colours, strict=True):
        ax.plot(
            z,
            analytic.circle_of_confusion_mm(focal, n, focus, z) * 1000,
            "-",
            color=col,
            label=f"f/{n:g}: c = A·v₁·|1/S₁ − 1/S₂| (analytic)",
        )
        meas = []
        for d in depths:
            res = ctx.render(_edge_scene(d, w, 12, spp, focal, n, focus))
            fit = fit_edge_blur_px(edge_profile(res.image, axis=1))
            meas.append(fit["blur_diameter_px"] * res.geometry.pixel_pitch_mm[0] * 1000)
        ax.plot(depths, meas, "o", color=col, mfc="white", mew=2, ms=9, label=f"f/{n:g}: edge fit on render")
        ctx.measured[f"coc_um_f{n:g}"] = {f"{d:g}m": float(m) for d, m in zip(depths, meas, strict=True)}
    ax.axvline(focus, color=C["black"], ls=":", lw=1.5)
    ax.text(focus, ax.get_ylim()[1] * 0.95, " focus S₁ = 2 m", va="top")
    ax.axhline(pitch_mm * 1000, color=C["black"], ls="--", lw=1)
    ax.text(7.9, pitch_mm * 1000, f"pixel pitch {pitch_mm * 1000:.0f} µm", ha="right", va="bottom")
    ax.set_xlabel("object depth S₂ (m)")
    ax.set_ylabel("blur-disc diameter c (µm on the sensor)")
    ax.set_title("Circle of confusion, 50 mm lens focused at 2 m")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return fig


def depth_of_field_chart(ctx):
    """Near and far limits of sharpness against focus distance for several f-numbers."""
    from lenssim.optics import analytic

    focal, coc = 50.0, 0.03
    s = np.geomspace(0.5, 60, 400)
    fig, axes = new_figure(1, 1, height_in=6.4)
    ax = axes[0, 0]
    for N, col in zip(
        (1.4, 2.8, 5.6, 11.0, 22.0),
        [C["blue"], C["vermillion"], C["green"], C["purple"], C["orange"]],
        strict=True,
    ):
        near, far = analytic.depth_of_field_m(focal, N, s, coc)
        far = np.where(np.isfinite(far), far, 1e4)
        ax.fill_between(s, near, far, color=col, alpha=0.12)
        ax.plot(s, near, "-", color=col, label=f"f/{N:g}")
        ax.plot(s, far, "--", color=col)
        H = float(analytic.hyperfocal_distance_m(focal, N, coc))
        if H < s[-1]:
            ax.plot([H], [float(analytic.depth_of_field_m(focal, N, H, coc)[0])], "v", color=col, ms=9)
    ax.plot(s, s, ":", color=C["black"], lw=1, label="focus distance")
    ax.plot([], [], "-", color="gray", label="near limit D_N")
    ax.plot([], [], "--", color="gray", label="far limit D_F")
    ax.plot([], [], "v", color="gray", label="hyperfocal H (near = H/2…)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(0.3, 300)
    ax.set_xlim(s[0], s[-1])
    ax.set_xlabel("focus distance S₁ (m)")
    ax.set_ylabel("limit of acceptable sharpness (m)")
    ax.set_title(f"Depth of field, {focal:g} mm lens, c_max = {coc * 1000:g} µm (exact thin-lens forms)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(ncol=2, fontsize=12)
    fig.tight_layout()
    return fig


def exposure_vs_f_number(ctx):
    """Exact on-axis irradiance πL·sin²α against the small-aperture formula, with rendered points."""
    from lenssim.optics import analytic
    from lenssim.validation.measure import block_means, luminance

    data = _scene_data("natural_vignetting.yaml")
    data["camera"]["focal_length_mm"] = 50.0
    data["camera"]["focus_distance_m"] = 5.0
    stops = _series([1.0, 1.4, 2.0, 2.8, 4.0, 5.6, 8.0, 16.0], ctx.quality.series + 1)
    meas = []
    for N in stops:
        res = ctx.render(data, [f"camera.f_number={N}"])
        lum = luminance(res.image)
        h, w = lum.shape
        b = max(2, min(h, w) // 8)
        meas.append(
            float(block_means(lum[(h - b) // 2 : (h + b) // 2, (w - b) // 2 : (w + b) // 2], b)[0, 0])
        )
    g = res.geometry
    v = g.image_distance_mm
    N = np.geomspace(0.7, 22, 300)
    a = analytic.aperture_diameter_mm(50.0, N) / 2
    exact = analytic.on_axis_irradiance(1.0, a, v)
    small = analytic.cos4_irradiance(1.0, 2 * a, v, 0.0)
    fig, axes = new_figure(1, 2, height_in=5.6)
    ax = axes[0, 0]
    ax.loglog(N, exact, "-", color=C["blue"], label="exact πL·sin²α")
    ax.loglog(N, small, "--", color=C["vermillion"], label="small aperture L·(π/4)(A/v)²")
    ax.loglog(stops, meas, "o", color=C["black"], mfc="white", mew=2, ms=9, label="render (centre block)")
    ax.set_xlabel("f-number N")
    ax.set_ylabel("on-axis irradiance E (W/m², L = 1 W/(m²·sr))")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax = axes[0, 1]
    ax.semilogx(N, small / exact, "--", color=C["vermillion"], label="small-aperture / exact")
    m_exact = analytic.on_axis_irradiance(1.0, analytic.aperture_diameter_mm(50.0, np.array(stops)) / 2, v)
    ax.semilogx(
        stops,
        np.array(meas) / m_exact,
        "o",
        color=C["black"],
        mfc="white",
        mew=2,
        ms=9,
        label="render / exact",
    )
    ax.axhline(1, color=C["blue"], lw=1)
    ax.set_xlabel("f-number N")
    ax.set_ylabel("ratio")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.suptitle(f"Exposure against f-number (50 mm focused at 5 m, v = {v:.2f} mm)")
    ctx.measured["render_over_exact"] = {
        f"f/{n:g}": float(r) for n, r in zip(stops, np.array(meas) / m_exact, strict=True)
    }
    fig.tight_layout()
    return fig


def _falloff(ctx, data, title, stops_key=True):
    from lenssim.optics import analytic
    from lenssim.validation.measure import luminance

    res = ctx.render(data)
    g = res.geometry
    lum = luminance(res.image)
    h, w = lum.shape
    b = max(2, w // 48)
    prof, v_c = _centre_band(lum, b)
    u_c = np.arange(len(prof)) * b + (b - 1) / 2
    Kinv = np.linalg.inv(g.K)
    uu = np.linspace(0, w - 1, 121)
    xn = Kinv[0, 0] * uu + Kinv[0, 1] * v_c + Kinv[0, 2]
    yn = np.full_like(xn, Kinv[1, 1] * v_c + Kinv[1, 2])
    rho = np.hypot(xn, yn) * g.image_distance_mm
    natural = analytic.disc_irradiance(1.0, g.aperture_radius_mm, g.image_distance_mm, rho)
    theta = analytic.field_angle_rad(rho, g.image_distance_mm)
    cos4 = analytic.cos4_irradiance(1.0, g.aperture_diameter_mm, g.image_distance_mm, theta)
    curves = {
        "exact disc formula (Howell), natural only": (natural, C["blue"], "-"),
        "cos⁴ law L·(π/4)(A/v)²·cos⁴θ": (cos4, C["vermillion"], "--"),
    }
    if g.stops:
        stopped = analytic.vignetted_irradiance(
            1.0,
            g.aperture_radius_mm,
            g.image_distance_mm,
            np.stack([xn, yn], -1),
            stops=list(g.stops),
            conjugate_distance_mm=g.focus_distance_m * MM_PER_M,
            n_radial=80,
            n_angular=160,
        )
        curves = {"aperture ∩ barrel stop (quadrature)": (stopped, C["green"], "-"), **curves}
    fig, axes = new_figure(1, 2, height_in=5.2, width_ratios=[1, 1.35])
    show_image(axes[0, 0], srgb(res.image, ctx.exposures([res.image])[0]), "render (auto exposure)")
    axes[0, 0].axhspan(v_c - b / 2, v_c + b / 2, color=C["yellow"], alpha=0.35)
    ax = axes[0, 1]
    field = np.degrees(np.arctan((uu - g.K[0, 2]) * g.pixel_pitch_mm[0] / g.image_distance_mm))
    for label, (y, col, ls) in curves.items():
        ax.plot(field, y, ls, color=col, label=label)
    fu = np.degrees(np.arctan((u_c - g.K[0, 2]) * g.pixel_pitch_mm[0] / g.image_distance_mm))
    ax.plot(fu, prof, "o", color=C["black"], mfc="white", mew=1.5, ms=7, label=f"render, {b}×{b} px blocks")
    ax.set_xlabel("field angle along the centre row (°)")
    ax.set_ylabel("irradiance E (W/m², L = 1)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=12, loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    return fig, res, (u_c, prof)


def natural_vignetting(ctx):
    """Fall-off across a uniform emitter at f/1.4: render, exact disc formula and cos⁴."""
    fig, res, _ = _falloff(
        ctx,
        "natural_vignetting.yaml",
        "Natural vignetting, 24 mm f/1.4: the render follows the exact disc formula, not cos⁴",
    )
    g = res.geometry
    fig.axes[1].set_title(f"f/{g.f_number:g}, v = {g.image_distance_mm:.2f} mm")
    return fig


def optical_vignetting(ctx):
    """A lens barrel clipping the aperture: fall-off against the stop's overlap quadrature."""
    data = _scene_data("optical_vignetting.yaml")
    data["objects"] = [o for o in data["objects"] if o["type"] != "sphere"]  # the uniform emitter only
    fig, res, _ = _falloff(ctx, data, "Optical vignetting: a barrel stop (36 mm at 30 mm) at f/1.4")
    return fig


def cats_eye(ctx):
    """Defocused point sources across the field: the aperture clipped into cat's eyes by the barrel."""
    from lenssim.optics import analytic

    res = ctx.render("optical_vignetting.yaml")
    g = res.geometry
    loaded = ctx.load("optical_vignetting.yaml")
    pts = np.array([o.center for o in loaded.scene.objects if o.type == "sphere"], float)
    uv = g.project(pts)
    order = np.argsort(np.hypot(uv[:, 0] - g.K[0, 2], uv[:, 1] - g.K[1, 2]))
    c_px = float(np.max(g.coc_px(g.depth_m(pts))))
    half = int(np.ceil(0.65 * c_px)) + 1
    img = res.image
    scale = ctx.exposures([img])[0]
    n = len(order)
    fig, axes = new_figure(1, n, height_in=2.6)
    t = np.linspace(0, 2 * np.pi, 200)
    for ax, i in zip(axes[0], order, strict=True):
        u, v = np.round(uv[i]).astype(int)
        # pad with black so that a highlight near the border keeps the crop centred on it
        padded = np.pad(img, ((half, half), (half, half), (0, 0)))
        crop = padded[v : v + 2 * half + 1, u : u + 2 * half + 1]
        ax.imshow(srgb(crop, scale), interpolation="nearest")
        ax.set_xticks([])
        ax.set_yticks([])
        pc = g.world_to_camera(pts[i : i + 1])[0]
        phi = np.degrees(np.arctan(np.hypot(pc[0], pc[1]) / pc[2]))
        stop_d, stop_z = g.stops[0]
        frac = float(
            analytic.unvignetted_fraction(
                g.aperture_radius_mm, stop_d / 2, stop_z, pc[2] * MM_PER_M, np.radians(phi)
            )
        )
        ax.set_title(f"{phi:.1f}°\n{100 * frac:.0f} % open", fontsize=12)
        r = c_px / 2
        ax.plot(
            half + r * np.cos(t) + (uv[i, 0] - u),
            half + r * np.sin(t) + (uv[i, 1] - v),
            ":",
            color=C["sky"],
            lw=1,
        )
    fig.suptitle(
        "Cat's-eye bokeh: field angle, and the open fraction of the aperture (circle–circle overlap)"
    )
    fig.tight_layout()
    return fig


def bokeh_shapes(ctx):
    """Out-of-focus highlights take the aperture's shape: circle, 5, 6 and 9 blades."""
    blades = [0, 5, 6, 9]
    renders = [(b, ctx.render("bokeh_blades.yaml", [f"camera.aperture.blades={b}"])) for b in blades]
    scales = ctx.exposures([r.image for _, r in renders])
    loaded = ctx.load("bokeh_blades.yaml")
    lights = [o for o in loaded.scene.objects if o.emission is not None and o.type == "sphere"]
    p = np.array(lights[0].center, float)[None]
    fig, axes = new_figure(2, len(blades), height_in=6.4)
    for j, ((b, res), s) in enumerate(zip(renders, scales, strict=True)):
        g = res.geometry
        show_image(axes[0, j], srgb(res.image, s), "circle" if b == 0 else f"{b} blades", pixel_axes=False)
        uv = g.project(p)[0]
        c = float(g.coc_px(g.depth_m(p))[0])
        half = int(np.ceil(0.7 * c)) + 1
        u, v = np.round(uv).astype(int)
        crop = res.image[max(0, v - half) : v + half + 1, max(0, u - half) : u + half + 1]
        ax = axes[1, j]
        ax.imshow(
            srgb(crop, s),
            interpolation="nearest",
            extent=(u - half - 0.5, u + half + 0.5, v + half + 0.5, v - half - 0.5),
        )
        verts = g.aperture.vertices_mm if b else None
        if verts is not None and len(verts):
            # behind the focus plane the shape is inverted: rotated by 180°
            vv = -np.asarray(verts, float) / g.aperture_radius_mm * c / 2
            vv = np.vstack([vv, vv[:1]])
            ax.plot(uv[0] + vv[:, 0], uv[1] + vv[:, 1], "--", color=C["sky"], lw=1.5)
        else:
            t = np.linspace(0, 2 * np.pi, 200)
            ax.plot(uv[0] + c / 2 * np.cos(t), uv[1] + c / 2 * np.sin(t), "--", color=C["sky"], lw=1.5)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"zoom; predicted outline, {c:.1f} px", fontsize=12)
    fig.suptitle("Bokeh: a far highlight images as the aperture, scaled by c/pitch and rotated 180°")
    fig.tight_layout()
    return fig


def _ee_diameter_px(img2d, fraction=0.5):
    """Diameter (px) of the circle about the image's centroid holding ``fraction`` of its energy."""
    from lenssim.validation.measure import blob_centroids, radial_coordinate_px

    img = np.clip(np.asarray(img2d, dtype=np.float64), 0.0, None)
    if not img.sum() > 0:  # no ray found the point (test quality: 40 px, few samples)
        return float("nan")
    h, w = img.shape
    cu, cv = blob_centroids(img, [((w - 1) / 2, (h - 1) / 2)], window_px=min(h, w) / 2 - 1, background=0.0)[0]
    r = radial_coordinate_px(img.shape, cu, cv).ravel()
    order = np.argsort(r)
    cum = np.cumsum(img.ravel()[order])
    cum /= cum[-1]
    return float(2 * np.interp(fraction, cum, r[order]))


def _pinhole_psf_scene(ctx, h, v_mm, z_m):
    w = {"test": 40, "draft": 96}.get(ctx.quality.name, 192)
    return {
        "name": "pinhole_psf",
        "render": {
            "spp": {"test": 32, "draft": 64}.get(ctx.quality.name, 256),
            "seed": 0,
            "integrator": "direct",
            "sampler": FIGURE_SAMPLER,
        },
        "camera": {
            "model": "pinhole",
            "sensor": {"width_mm": 2.0, "resolution": [w, w]},
            "focal_length_mm": v_mm,
            "aperture_diameter_mm": h,
            "diffraction": "fresnel",
        },
        "objects": [{"type": "sphere", "center": [0, 0, z_m], "radius": 0.0005, "emission": 1e6}],
    }


def pinhole_size(ctx):
    """Geometric blur against diffraction as the pinhole grows, with Rayleigh's optimum and renders."""
    from lenssim.optics import analytic

    v_mm, lam_nm, z_m = 50.0, 550.0, 3.0
    d = np.geomspace(0.05, 1.5, 300)
    geo = analytic.pinhole_blur_diameter_mm(d, v_mm, z_m)
    dif = 2 * analytic.airy_first_zero_radius_mm(lam_nm, v_mm, d)
    best = float(analytic.rayleigh_pinhole_diameter_mm(v_mm, lam_nm))
    holes = [0.5 * best, best, 2 * best]
    renders = [(h, ctx.render("pinhole_size.yaml", [f"camera.aperture_diameter_mm={h}"])) for h in holes]
    scales = ctx.exposures([r.image for _, r in renders])
    fig = new_figure(1, 1, height_in=10.5)[0]
    fig.clear()
    gs = fig.add_gridspec(3, 3, height_ratios=[1.3, 1, 1.1])
    ax = fig.add_subplot(gs[0, :])
    ax.loglog(d, geo * 1000, "--", color=C["blue"], label="geometric d·(z + v)/z")
    ax.loglog(d, dif * 1000, ":", color=C["vermillion"], label="Airy diameter 2.44·λv/d")
    ax.loglog(d, np.hypot(geo, dif) * 1000, "-", color=C["black"], label="combined (root sum of squares)")
    ax.axvline(best, color=C["green"], lw=2, label=f"Rayleigh d = 1.9·√(vλ) = {best:.3f} mm")
    for h in holes:
        ax.plot(
            [h],
            [
                float(
                    np.hypot(
                        analytic.pinhole_blur_diameter_mm(h, v_mm, z_m),
                        2 * analytic.airy_first_zero_radius_mm(lam_nm, v_mm, h),
                    )
                )
                * 1000
            ],
            "o",
            color=C["orange"],
            ms=9,
        )
    # Measured points: the 50 % encircled-energy diameter of a point's rendered image (steep in
    # r, so robust to the PSF's cropped tails; the 84 % one sits on the Airy ring's flat dark
    # ring), against the same measure of the exact Fresnel PSF of each hole
    # (optics.diffraction.psf_fresnel_pinhole, cropped to the image as the render's is). Its limits:
    # √0.5·d for a uniform disc, 1.029·λv/d for the Airy pattern.
    from lenssim.optics.diffraction import RGB_WAVELENGTHS_NM, psf_fresnel_pinhole

    lam_g = float(RGB_WAVELENGTHS_NM[1])
    measured_holes = [0.35 * best, 0.5 * best, best, 2 * best, 3.5 * best]
    psfs = {h: ctx.render(_pinhole_psf_scene(ctx, h, v_mm, z_m), square=True) for h in measured_holes}
    ee_meas, ee_pred = [], []
    for h, res in psfs.items():
        g = res.geometry
        pitch_um = g.pixel_pitch_mm[0] * 1000
        ee_meas.append(_ee_diameter_px(res.image[..., 1]) * pitch_um)
        cap = res.image.shape[0] // 2  # the render's PSF is cropped to the image likewise
        ker = psf_fresnel_pinhole(g.pixel_pitch_mm[0], g.image_distance_mm, h, lam_g, radius_px=cap)
        ee_pred.append(_ee_diameter_px(ker) * pitch_um)
    d_fine = np.geomspace(min(measured_holes), max(measured_holes), 14)
    g0 = next(iter(psfs.values())).geometry
    cap0 = next(iter(psfs.values())).image.shape[0] // 2
    ee_fine = [
        _ee_diameter_px(
            psf_fresnel_pinhole(g0.pixel_pitch_mm[0], g0.image_distance_mm, h, lam_g, radius_px=cap0)
        )
        * g0.pixel_pitch_mm[0]
        * 1000
        for h in d_fine
    ]
    ax.loglog(d_fine, ee_fine, "-", color=C["sky"], lw=1.5, label="50 % energy diameter, exact Fresnel PSF")
    ax.loglog(
        measured_holes,
        ee_meas,
        "s",
        color=C["purple"],
        ms=9,
        mfc="none",
        mew=2,
        label="50 % energy diameter, rendered",
    )
    err = np.array(ee_meas) / np.array(ee_pred) - 1
    ctx.measured["pinhole_ee50_diameter_um"] = {
        f"{h:.4f}mm": {"rendered": float(m), "fresnel_psf": float(q)}
        for h, m, q in zip(measured_holes, ee_meas, ee_pred, strict=True)
    }
    ctx.measured["pinhole_ee50_max_relative_error"] = float(np.abs(err).max())
    ax.set_xlabel("pinhole diameter d (mm)")
    ax.set_ylabel("blur diameter (µm)")
    ax.set_title(
        f"Pinhole size, v = {v_mm:g} mm, λ = {lam_nm:g} nm, object at {z_m:g} m; "
        f"rendered vs Fresnel within {100 * np.abs(err).max():.1f} %"
    )
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=12)
    for j, ((h, res), s) in enumerate(zip(renders, scales, strict=True)):
        a = fig.add_subplot(gs[1, j])
        show_image(a, srgb(res.image, s), f"d = {h:.3f} mm (Fresnel diffraction)", pixel_axes=False)
    # Point-spread images of an on-axis point at z, log display, with the two predicted sizes.
    w = {"test": 40, "draft": 96}.get(ctx.quality.name, 192)
    t = np.linspace(0, 2 * np.pi, 200)
    for j, h in enumerate(holes):
        res = psfs[h] if h in psfs else ctx.render(_pinhole_psf_scene(ctx, h, v_mm, z_m), square=True)
        g = res.geometry
        psf = res.image[..., 1] / res.image[..., 1].max()
        a = fig.add_subplot(gs[2, j])
        pitch = g.pixel_pitch_mm[0]
        ext = np.array([-w / 2, w / 2]) * pitch * 1000
        im = a.imshow(
            np.log10(np.maximum(psf, 1e-4)),
            cmap="cividis",
            vmin=-3,
            vmax=0,
            extent=(ext[0], ext[1], ext[1], ext[0]),
            interpolation="nearest",
        )
        r_geo = float(analytic.pinhole_blur_diameter_mm(h, v_mm, z_m)) / 2 * 1000
        r_airy = float(analytic.airy_first_zero_radius_mm(lam_nm, v_mm, h)) * 1000
        a.plot(r_geo * np.cos(t), r_geo * np.sin(t), "--", color=C["orange"], lw=1.5)
        a.plot(r_airy * np.cos(t), r_airy * np.sin(t), ":", color=C["sky"], lw=2)
        a.set_xlabel("x on the sensor (µm)")
        if j == 0:
            a.set_ylabel("y (µm)")
            a.plot([], [], "--", color=C["orange"], label="geometric disc")
            a.plot([], [], ":", color=C["sky"], label="Airy first dark ring")
            a.legend(loc="lower left", fontsize=10, framealpha=0.8)
        a.set_title(f"PSF, d = {h:.3f} mm (green)", fontsize=13)
        fig.colorbar(im, ax=a, fraction=0.046, pad=0.02, label="log₁₀ E/E_max")
    fig.tight_layout()
    return fig


def pinhole_vs_lens(ctx):
    """A 0.25 mm pinhole against a 50 mm f/2 lens of (nearly) the same view: light and sharpness."""
    from lenssim.optics import analytic
    from lenssim.validation.measure import block_means, luminance

    hole = 0.25
    lens = ctx.render("aperture_exposure.yaml", ["camera.f_number=2.0"])
    v_lens = lens.geometry.image_distance_mm
    pin = ctx.render(
        "aperture_exposure.yaml",
        [
            "camera.model=pinhole",
            f"camera.focal_length_mm={v_lens}",
            f"camera.aperture_diameter_mm={hole}",
            "camera.f_number=null",
            "camera.focus_distance_m=null",
        ],
    )
    renders = [("thin lens 50 mm f/2", lens), (f"pinhole d = {hole} mm at v = {v_lens:.1f} mm", pin)]
    scales = ctx.exposures([r.image for _, r in renders])
    meas, pred = [], []
    for _, res in renders:
        lum = luminance(res.image)
        h, w = lum.shape
        b = max(2, min(h, w) // 8)
        meas.append(
            float(block_means(lum[(h - b) // 2 : (h + b) // 2, (w - b) // 2 : (w + b) // 2], b)[0, 0])
        )
        g = res.geometry
        pred.append(float(analytic.on_axis_irradiance(1.0, g.aperture_radius_mm, g.image_distance_mm)))
    fig = new_figure(1, 1, height_in=5.0)[0]
    fig.clear()
    gs = fig.add_gridspec(1, 3, width_ratios=[1, 1, 0.8])
    for j, ((title, res), s) in enumerate(zip(renders, scales, strict=True)):
        show_image(fig.add_subplot(gs[0, j]), srgb(res.image, s), title, pixel_axes=False)
    ax = fig.add_subplot(gs[0, 2])
    x = np.arange(2)
    ax.bar(x - 0.18, np.array(pred) / pred[0], 0.36, color=C["blue"], label="πL·sin²α (analytic)")
    ax.bar(x + 0.18, np.array(meas) / meas[0], 0.36, color=C["orange"], label="render, centre block")
    ax.set_yscale("log")
    ax.set_xticks(x, ["lens f/2", f"pinhole {hole} mm"])
    ax.set_ylabel("irradiance relative to the lens")
    ax.legend(fontsize=12, loc="upper right")
    ratio = pred[0] / pred[1]
    ax.set_title(f"lens gathers {ratio:.0f}× more light")
    ctx.measured["lens_over_pinhole"] = {"analytic": ratio, "render": meas[0] / meas[1]}
    fig.suptitle("Pinhole against lens at one shared exposure: the hole is (v/d)² ≈ f/200, the lens f/2")
    fig.tight_layout()
    return fig


def vignetting_correction(ctx):
    """A barrel-vignetted uniform render divided by the camera's analytic relative illumination."""
    from lenssim.pipeline.flatfield import correct, relative_illumination
    from lenssim.validation.measure import luminance

    data = _scene_data("optical_vignetting.yaml")
    data["objects"] = [o for o in data["objects"] if o["type"] != "sphere"]
    res = ctx.render(data)
    g = res.geometry
    flat = relative_illumination(g)
    fixed = correct(res.image, flat)
    lum, lum_fixed = luminance(res.image), luminance(fixed.image)
    b = max(2, g.resolution[0] // 48)
    before, v_c = _centre_band(lum, b)
    after, _ = _centre_band(lum_fixed, b)
    u_c = np.arange(len(before)) * b + (b - 1) / 2
    s = ctx.exposures([res.image])[0]
    fig, axes = new_figure(1, 3, height_in=4.4, width_ratios=[1, 1, 1.3])
    show_image(axes[0, 0], srgb(res.image, s), "render (vignetted)", pixel_axes=False)
    show_image(
        axes[0, 1],
        srgb(fixed.image, s * float(np.median(lum) / np.median(lum_fixed))),
        "÷ relative illumination",
        pixel_axes=False,
    )
    ax = axes[0, 2]
    ax.plot(u_c, before / before.max(), "o", color=C["vermillion"], mfc="white", ms=6, label="before")
    ax.plot(u_c, after / np.median(after), "s", color=C["blue"], ms=5, label="after flat-field")
    ax.plot(
        np.arange(g.resolution[0]),
        flat[int(round(v_c))] / flat.max(),
        "-",
        color=C["green"],
        label="analytic relative illumination",
    )
    ax.set_xlabel("u (px), centre row")
    ax.set_ylabel("relative irradiance")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=12)
    fig.suptitle(
        "Vignetting correction: flat-field from the camera's own quadrature (aperture ∩ barrel stop)"
    )
    fig.tight_layout()
    return fig


FIGURES = [
    FigureSpec(
        "aperture-sweep",
        "depth of field and exposure across f-stops at one shared exposure",
        aperture_sweep,
        series=True,
    ),
    FigureSpec(
        "focus-sweep",
        "focus near, mid, far with every sphere's predicted blur disc",
        focus_sweep,
        series=True,
    ),
    FigureSpec(
        "coc-vs-depth", "circle of confusion vs depth: thin-lens curve and edge fits on renders", coc_vs_depth
    ),
    FigureSpec(
        "depth-of-field-chart",
        "near/far limits vs focus distance for several f-numbers (analytic)",
        depth_of_field_chart,
    ),
    FigureSpec(
        "exposure-vs-f-number",
        "πL·sin²α vs the small-aperture formula, with rendered points",
        exposure_vs_f_number,
    ),
    FigureSpec(
        "natural-vignetting", "fall-off profile: render vs exact disc formula vs cos⁴", natural_vignetting
    ),
    FigureSpec(
        "optical-vignetting",
        "barrel-stop fall-off: render vs overlap quadrature vs natural",
        optical_vignetting,
    ),
    FigureSpec("cats-eye", "defocused highlights clipped by the barrel into cat's eyes", cats_eye),
    FigureSpec(
        "bokeh-shapes",
        "circle, 5, 6, 9 blades: highlights with predicted outlines",
        bokeh_shapes,
        series=True,
    ),
    FigureSpec(
        "pinhole-size",
        "geometric vs diffraction blur with Rayleigh's optimum, and renders",
        pinhole_size,
        series=True,
    ),
    FigureSpec(
        "pinhole-vs-lens",
        "light gathered by a pinhole and by a lens of the same view",
        pinhole_vs_lens,
        series=True,
    ),
    FigureSpec(
        "vignetting-correction",
        "flat-field correction of a vignetted render by the analytic map",
        vignetting_correction,
    ),
]
