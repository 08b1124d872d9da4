"""Sensor figures: the Bayer pipeline and its demosaicers, photon transfer and ISO."""

from __future__ import annotations

import numpy as np

from lenssim.figures._base import FIGURE_SAMPLER, FigureSpec, new_figure, show_image, srgb
from lenssim.figures._base import OKABE_ITO as C


def _zoom(ax, img8, box, parent_ax=None, colour=C["yellow"]):
    """Show a crop ``box = (u0, v0, size)`` of an sRGB image; outline it on ``parent_ax``."""
    from matplotlib.patches import Rectangle

    u0, v0, n = box
    ax.imshow(
        img8[v0 : v0 + n, u0 : u0 + n],
        interpolation="nearest",
        extent=(u0 - 0.5, u0 + n - 0.5, v0 + n - 0.5, v0 - 0.5),
    )
    ax.set_xticks([])
    ax.set_yticks([])
    for side in ax.spines.values():
        side.set_edgecolor(colour)
        side.set_linewidth(2)
    if parent_ax is not None:
        parent_ax.add_patch(Rectangle((u0 - 0.5, v0 - 0.5), n, n, fill=False, ec=colour, lw=2))


def bayer_pipeline(ctx):
    """Full-colour irradiance → RGGB mosaic → bilinear, Malvar 2004, Menon 2007, with CPSNR and zooms."""
    from lenssim.pipeline.cfa import cfa_colour_image, mosaic
    from lenssim.pipeline.demosaic import cpsnr, demosaic

    res = ctx.render("bayer_demosaic.yaml", ["camera.sensor.noise=false"])
    pattern = res.geometry and "RGGB"
    ref = np.asarray(res.image, float)
    ref = ref / ref.max()  # the noise-free full-colour image, peak 1
    raw = mosaic(ref, pattern)
    methods = [("bilinear", "bilinear"), ("malvar2004", "Malvar 2004"), ("menon2007", "Menon 2007")]
    outs = {m: np.clip(demosaic(raw, pattern, m), 0, None) for m, _ in methods}
    scores = {m: float(cpsnr(ref, outs[m], peak=1.0)) for m, _ in methods}
    ctx.measured["cpsnr_db"] = scores
    h, w = raw.shape
    n = max(8, w // 6)
    box = (int(w * 0.42), int(h * 0.22), n)  # a detailed region (the astronaut's face and flag)
    fig, axes = new_figure(2, 5, height_in=6.0)
    panels = [("scene (full colour)", ref), ("RGGB mosaic", cfa_colour_image(raw, pattern))]
    panels += [(f"{label}\nCPSNR {scores[m]:.1f} dB", outs[m]) for m, label in methods]
    for j, (title, img) in enumerate(panels):
        img8 = srgb(img, 1.0)
        show_image(axes[0, j], img8, title, pixel_axes=False)
        _zoom(axes[1, j], img8, box, axes[0, j])
    fig.suptitle(
        "Bayer pipeline: one RGGB sample per pixel, three demosaicers (noise off, 8 px border dropped)"
    )
    fig.tight_layout()
    return fig


def sensor_noise(ctx):
    """Images across ISO at equal signal, and the photon-transfer curve of the scene's sensor."""
    from lenssim.pipeline.chain import electrons_from_render
    from lenssim.pipeline.chain import sensor_noise as noise_params
    from lenssim.pipeline.noise import expected_dn, snr_emva1288
    from lenssim.validation.photon_transfer import photon_transfer, simulate_pairs

    base_iso, base_t = 3200.0, 0.0167
    isos = [400.0, 1600.0, 6400.0]
    # Electrons per pixel grow with the pixel's area: a preview resolution would change the
    # noise (and clip), so this figure keeps the scene's own pixel pitch (except at the test
    # quality, which checks the machinery only).
    native = 0 if ctx.quality.name == "test" else 768
    renders = [
        (
            iso,
            ctx.render(
                "sensor_noise.yaml",
                [f"camera.sensor.iso={iso}", f"camera.exposure_s={base_t * base_iso / iso}"],
                min_width_px=native,
            ),
        )
        for iso in isos
    ]
    images = [r.sensor.srgb_linear for _, r in renders]
    scales = ctx.exposures(images)
    fig = new_figure(1, 1, height_in=7.4)[0]
    fig.clear()
    gs = fig.add_gridspec(2, 3, height_ratios=[1, 1.2])
    for j, ((iso, res), s) in enumerate(zip(renders, scales, strict=True)):
        ax = fig.add_subplot(gs[0, j])
        t = res.sensor.info.get("exposure", {}).get("exposure_s", base_t * base_iso / iso)
        show_image(
            ax, srgb(res.sensor.srgb_linear, s), f"ISO {iso:g}, {1e3 * float(t):.1f} ms", pixel_axes=False
        )
    # Photon transfer of the same sensor: the electron rate of the render's brightest decile,
    # flat-field pairs drawn by the sensor model the render went through.
    iso, res = renders[1]
    loaded = ctx.load("sensor_noise.yaml", [f"camera.sensor.iso={iso}"], min_width_px=native)
    cam = loaded.scene.camera
    params = noise_params(cam.sensor)
    e = electrons_from_render(res.image, cam, res.geometry, res.spectral_film, exposure_s=1.0)[..., 1]
    rate = float(np.percentile(e, 90))
    t_sat = params.saturation_e / rate
    exposures = np.geomspace(t_sat * 1e-4, t_sat * 1.5, 18 if ctx.quality.name != "test" else 8)
    side = 64 if ctx.quality.name != "test" else 24
    flats, darks = simulate_pairs(rate, exposures, (side, side), params, np.random.default_rng(0))
    ptc = photon_transfer(flats, darks, exposures)
    ctx.measured["photon_transfer"] = {
        "gain_dn_per_e": float(ptc.gain_dn_per_e),
        "true_gain_dn_per_e": float(params.gain_dn_per_e),
        "read_noise_e": float(ptc.read_noise_e),
    }
    ax = fig.add_subplot(gs[1, :2])
    mu_e = rate * exposures
    # dark-subtracted: σ_y² − σ_y.dark² = K²·μ_e = K·(μ_y − μ_y.dark), the EMVA 1288 line of slope K
    mean = expected_dn(mu_e, exposures, params) - expected_dn(0.0 * mu_e, exposures, params)
    ok = mu_e < params.saturation_e
    ax.loglog(
        mean[ok],
        params.gain_dn_per_e * mean[ok],
        "-",
        color=C["blue"],
        label="EMVA 1288: K·(μ_y − μ_dark), K from ISO",
    )
    ax.loglog(
        ptc.mean_dn,
        ptc.variance_dn2,
        "o",
        color=C["vermillion"],
        mfc="white",
        mew=2,
        label="½·var(A − B) − dark, simulated pairs",
    )
    ax.set_xlabel("mean signal μ_y − μ_dark (DN)")
    ax.set_ylabel("σ_y² − σ_dark² (DN²)")
    ax.set_title(
        f"photon transfer at ISO {iso:g}: fitted K = {ptc.gain_dn_per_e:.4f} DN/e⁻ "
        f"(model {params.gain_dn_per_e:.4f})"
    )
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=12)
    ax = fig.add_subplot(gs[1, 2])
    ax.loglog(mu_e[ok], snr_emva1288(mu_e[ok], params, exposures[ok]), "-", color=C["blue"], label="EMVA SNR")
    ax.loglog(mu_e[ok], np.sqrt(mu_e[ok]), ":", color=C["black"], label="shot limit √μ_e")
    ax.set_xlabel("signal μ_e (e⁻)")
    ax.set_ylabel("SNR")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=12)
    pitch_um = res.geometry.pixel_pitch_mm[0] * 1000
    fig.suptitle(f"Sensor noise: equal signal (exposure ∝ 1/ISO), pixel pitch {pitch_um:.1f} µm")
    fig.tight_layout()
    return fig


def colour_spaces(ctx):
    """A render split into RGB, HSV, YCbCr (BT.709) and CIE L*a*b* channels (colour-science)."""
    import colour

    res = ctx.render("bayer_demosaic.yaml", ["camera.sensor.noise=false"])
    rgb = np.clip(res.sensor.srgb_linear * ctx.exposures([res.sensor.srgb_linear])[0], 0, 1)
    encoded = colour.cctf_encoding(rgb, function="sRGB")
    hsv = colour.RGB_to_HSV(encoded)
    ycbcr = colour.RGB_to_YCbCr(
        encoded, K=colour.WEIGHTS_YCBCR["ITU-R BT.709"], out_legal=False, out_int=False
    )
    lab = colour.XYZ_to_Lab(colour.sRGB_to_XYZ(encoded))
    rows = [
        ("sRGB", encoded, ["R", "G", "B"], [(0, 1)] * 3),
        ("HSV", hsv, ["H (hue, turns)", "S", "V"], [(0, 1)] * 3),
        ("YCbCr BT.709", ycbcr, ["Y′", "Cb", "Cr"], [(0, 1), (-0.5, 0.5), (-0.5, 0.5)]),
        ("CIE L*a*b* (D65)", lab, ["L*", "a*", "b*"], [(0, 100), (-60, 60), (-60, 60)]),
    ]
    fig, axes = new_figure(4, 4, height_in=12.0)
    for i, (space, img, names, ranges) in enumerate(rows):
        show_image(axes[i, 0], srgb(rgb, 1.0), "render (sRGB)" if i == 0 else space, pixel_axes=False)
        for j in range(3):
            ax = axes[i, j + 1]
            cmap = "twilight" if names[j].startswith("H ") else ("RdBu_r" if ranges[j][0] < 0 else "cividis")
            im = ax.imshow(
                img[..., j], cmap=cmap, vmin=ranges[j][0], vmax=ranges[j][1], interpolation="nearest"
            )
            ax.set_title(f"{space}: {names[j]}", fontsize=13)
            ax.set_xticks([])
            ax.set_yticks([])
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02)
    fig.suptitle("Colour spaces of one render (conversions by colour-science)")
    fig.tight_layout()
    return fig


def adc_quantisation(ctx):
    """The same exposure through 4-, 6-, 8- and 12-bit ADCs: posterised shadows, and σ_q² = 1/12 DN²."""
    from lenssim.pipeline.chain import sensor_noise as noise_params

    bits = [4, 6, 8, 12]
    renders = []
    for b in bits:
        # the gain keeps the full well at the ADC's top code, so only the step size changes
        gain = (2**b - 1 - 64 * 2 ** (b - 12)) / 30000
        over = [
            "camera.sensor.noise=false",
            f"camera.sensor.adc_bits={b}",
            f"camera.sensor.gain_dn_per_e={gain}",
            f"camera.sensor.black_level_dn={64 * 2 ** (b - 12)}",
        ]
        renders.append((b, ctx.render("bayer_demosaic.yaml", over)))
    images = [r.sensor.srgb_linear for _, r in renders]
    # the output is in DN, whose size differs by 2^bits: each image gets its own scale (auto)
    scales = [
        ctx.exposures([im])[0] if ctx.png_exposure == "shared" else e
        for im, e in zip(images, ctx.exposures(images), strict=True)
    ]
    fig = new_figure(1, 1, height_in=7.0)[0]
    fig.clear()
    gs = fig.add_gridspec(2, 4, height_ratios=[1, 0.9])
    for j, ((b, res), s) in enumerate(zip(renders, scales, strict=True)):
        ax = fig.add_subplot(gs[0, j])
        h, w = res.sensor.srgb_linear.shape[:2]
        crop = res.sensor.srgb_linear[h // 2 :, : w // 2]  # the darker lower-left quarter
        show_image(ax, srgb(crop, s), f"{b}-bit ADC (zoom)", pixel_axes=False)
    ax = fig.add_subplot(gs[1, :])
    mu_e = np.geomspace(1, 30000, 300)
    for b, col in zip(bits, [C["vermillion"], C["orange"], C["green"], C["blue"]], strict=True):
        cam = ctx.load(
            "bayer_demosaic.yaml",
            [
                f"camera.sensor.adc_bits={b}",
                f"camera.sensor.gain_dn_per_e={(2**b - 1 - 64 * 2 ** (b - 12)) / 30000}",
                f"camera.sensor.black_level_dn={64 * 2 ** (b - 12)}",
            ],
        ).scene.camera
        params = noise_params(cam.sensor)
        sigma_q_e = np.sqrt(1 / 12) / params.gain_dn_per_e
        ax.loglog(
            mu_e,
            np.sqrt(mu_e) / np.full_like(mu_e, sigma_q_e),
            "-",
            color=col,
            label=f"{b} bit: step {1 / params.gain_dn_per_e:.0f} e⁻, σ_q = {sigma_q_e:.1f} e⁻",
        )
    ax.axhline(1, color=C["black"], ls=":", lw=1)
    ax.set_xlabel("signal μ_e (e⁻)")
    ax.set_ylabel("shot noise / quantisation noise")
    ax.set_title("quantisation hides below the shot noise when √μ_e > σ_q = step/√12")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=12)
    fig.suptitle("ADC quantisation (noise off in the images; the full well at the top code of each ADC)")
    fig.tight_layout()
    return fig


def white_balance(ctx):
    """A spectral ColorChecker under D65 and under tungsten (illuminant A), balanced for each."""
    tungsten = ["lights[0].radiance.illuminant=A", "lights[1].irradiance.illuminant=A"]
    cases = [
        ("D65 light, D65 balance", [], "{method: illuminant, illuminant: D65}"),
        ("tungsten light, D65 balance", tungsten, "{method: illuminant, illuminant: D65}"),
        ("tungsten light, A balance", tungsten, "{method: illuminant, illuminant: A}"),
        ("tungsten light, grey world", tungsten, "{method: gray_world}"),
    ]
    # A draft's larger pixels (same sensor, fewer pixels) collect (W/W′)² times the electrons
    # each: the exposure is shortened by that factor so the chart does not clip at full well.
    full = ctx.load("colorchecker.yaml", min_width_px=10**9)
    w_full = full.scene.camera.sensor.resolution[0]
    w_used = ctx.load("colorchecker.yaml").scene.camera.sensor.resolution[0]
    exposure = f"camera.exposure_s={full.scene.camera.exposure_s * (w_used / w_full) ** 2!r}"
    # The figure's sampler unless the user chose one (--set render.sampler=...).
    sampler = (
        []
        if any(o.startswith("render.sampler=") for o in ctx.overrides)
        else [f"render.sampler={FIGURE_SAMPLER}"]
    )
    renders = [
        (
            t,
            ctx.render(
                "colorchecker.yaml",
                o + [f"pipeline.white_balance={wb}", "camera.sensor.noise=false", exposure] + sampler,
            ),
        )
        for t, o, wb in cases
    ]
    import colour

    # Measured: the chromaticity xy of a grey patch (neutral 5) in each output, against the
    # analytic white points of CIE D65 (what a balanced sRGB image's grey should read) and CIE A
    # (what tungsten light looks like unbalanced), from colour-science.
    whites = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]
    xy_d65, xy_a = np.asarray(whites["D65"], float), np.asarray(whites["A"], float)
    expect = [xy_d65, xy_a, xy_d65, xy_d65]
    to_xyz = colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ
    loaded = ctx.load("colorchecker.yaml")
    grey = next(
        o
        for o in loaded.scene.objects
        if getattr(getattr(o, "reflectance", None), "colorchecker", None) == "neutral 5 (.70 D)"
    )
    fig = new_figure(1, 1, height_in=4.6)[0]
    fig.clear()
    gs = fig.add_gridspec(1, 5, width_ratios=[1, 1, 1, 1, 1.15])
    measured = []
    for j, (title, res) in enumerate(renders):
        img = res.sensor.srgb_linear
        ax = fig.add_subplot(gs[0, j])
        show_image(ax, srgb(img, ctx.exposures([img])[0]), title.replace(", ", "\n"), pixel_axes=False)
        u, v = res.geometry.project(np.asarray([grey.center], float))[0]
        half = max(1, round(0.25 * grey.size[0] * res.geometry.K[0, 0] / grey.center[2]))  # half the patch
        patch = img[
            int(round(v)) - half : int(round(v)) + half + 1, int(round(u)) - half : int(round(u)) + half + 1
        ]
        xyz = patch.reshape(-1, 3).mean(axis=0) @ np.asarray(to_xyz).T
        xy = xyz[:2] / xyz.sum()
        measured.append(xy)
        ax.plot(
            [u - half, u + half, u + half, u - half, u - half],
            [v - half, v - half, v + half, v + half, v - half],
            "-",
            color=C["yellow"],
            lw=1.2,
        )
        gains = res.sensor.info.get("white_balance", {}).get("gains")
        d = float(np.hypot(*(xy - expect[j])))
        label = f"grey xy ({xy[0]:.3f}, {xy[1]:.3f})\nΔxy {d:.3f} from {'A' if j == 1 else 'D65'}"
        if gains is not None:
            label = "gains " + ", ".join(f"{g:.2f}" for g in np.ravel(gains)) + "\n" + label
        ax.set_xlabel(label, fontsize=11)
        ctx.measured[title] = {
            "grey_xy": [float(c) for c in xy],
            "expected_xy": [float(c) for c in expect[j]],
            "delta_xy": d,
        }
    ctx.measured["grey_delta_xy_max"] = max(
        v["delta_xy"] for v in ctx.measured.values() if isinstance(v, dict)
    )
    ax = fig.add_subplot(gs[0, 4])
    ax.plot(*xy_d65, "*", color=C["black"], ms=14, label="D65 white (CIE)")
    ax.plot(*xy_a, "P", color=C["black"], ms=11, label="A white (CIE)")
    for j, ((title, _), xy) in enumerate(zip(renders, measured, strict=True)):
        ax.plot(*xy, "o", color=[C["blue"], C["vermillion"], C["green"], C["purple"]][j], ms=9, label=title)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title("grey patch chromaticity", fontsize=13)
    ax.set_xlim(0.27, 0.49)
    ax.set_ylim(0.30, 0.53)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    fig.suptitle("White balance: the pipeline's gains for the named illuminant (spectral render, Nikon 5100)")
    fig.tight_layout()
    return fig


FIGURES = [
    FigureSpec("bayer-pipeline", "scene → RGGB mosaic → three demosaicers, zooms and CPSNR", bayer_pipeline),
    FigureSpec(
        "sensor-noise", "images across ISO at equal signal; photon transfer curve", sensor_noise, series=True
    ),
    FigureSpec("colour-spaces", "a render split into RGB, HSV, YCbCr and L*a*b* channels", colour_spaces),
    FigureSpec(
        "adc-quantisation",
        "4- to 12-bit ADCs: posterised shadows; shot vs quantisation noise",
        adc_quantisation,
    ),
    FigureSpec("white-balance", "D65 against tungsten light, balanced for each", white_balance),
]
