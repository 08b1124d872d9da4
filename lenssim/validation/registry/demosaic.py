"""Demosaicing a rendered photograph: CPSNR of bilinear, Malvar 2004 and Menon 2007 against the
noise-free full-colour render (issue 4, §3 "Demosaicing").

Set-up: scikit-image's astronaut (512×512, sRGB-decoded by Mitsuba's bitmap) is the diffuse albedo
of a card that fills the frame of a 50 mm f/8 thin lens focused on it at 2 m, one texel per pixel,
lit along the axis by a directional light of irradiance π W/m² (a white texel has radiance 1). The
card is the front face of a 1 mm box, which shows the image upright (scenes/bayer_demosaic.yaml
says why not a rectangle). RGGB, noise off and no dark current, so the chain's raw frame is the
expected signal exactly.

Reference: the full-colour render through the same chain. The expected DN of every pixel in all
three channels, K·μ_e from ``sensor.electrons``, plus the black level, goes through
:func:`lenssim.pipeline.chain.process` with ``cfa: none``: black level, the same white-balance
gains (D65; in the RGB stand-in g = (540/610, 1, 540/465), a white's electrons being ∝ λ_c), no
demosaicing. Estimate: the chain's own raw frame through the same ``process`` with the Bayer
pattern and each demosaicer; since issue 12 the gains are applied to the mosaic sites before
demosaicing (docs/pipeline.md). Peak: both images are divided by the balanced DN of a perfect
white diffuser on the axis (the analytic on-axis irradiance of radiance 1, through the chain's own
electron conversion, times the gains: the same in all three channels), so white is 1 and CPSNR's
peak is 1, the scale of the photograph in linear light. The brightest rendered pixel is 0.996 (the
astronaut's white suit is 255; the box filter and the slight cos⁴ fall-off keep it under 1).

"Before" is the order the chain had until issue 12, demosaic then balance, scored against the
same reference: dividing by the balanced white undoes the gains, so it is the demosaic of the
unbalanced mosaic divided channel by channel by the unbalanced white, the figure the README
quoted (33.98 / 37.11 / 37.74 dB).

Measured (llvm_ad_rgb, direct integrator, 64 spp, RGGB, this test's seed 1):

============================================= ======== ======== ======== =========== =========
image                                         bilinear Malvar   Menon    Menon−Malvar Malvar−bil.
============================================= ======== ======== ======== =========== =========
photograph, sRGB-encoded / 255 (literature)   30.48    34.24    35.87    1.63        3.76
photograph, linear light                      30.10    33.70    35.48    1.78        3.60
render, demosaic then balance (before #12)    33.98    37.11    37.74    0.60–0.66 † 3.09–3.16 †
render, balance then demosaic (the chain)     33.98    38.01    38.79    0.78        4.03
============================================= ======== ======== ======== =========== =========

† over seeds 0, 1, 5 and the four patterns. The issue quotes 36.1 / 34.5 / 30.4 dB (Menon /
Malvar / bilinear) on the photograph and 39.1 / 38.4 / 33.9 dB on a render.
Balancing first gains Malvar 0.90 dB and Menon 1.05 dB: the raw is not white-balanced (a white
patch gives electrons ∝ λ_c, 610 : 540 : 465), and both methods take the other channels' detail
(Malvar's gradient correction, Menon's colour differences) as if the channels were on one scale.
Bilinear interpolates each channel from its own sites only, so diagonal gains commute with it: its
score does not change (to rounding), which the test checks too.
The render differs from the linear photograph by 36.6 dB: each pixel averages (box filter) a
bilinear lookup of the texture, a little blur that makes every method better and narrows
Menon's lead over Malvar. Monte Carlo noise is negligible with this light: 64 and 256 spp
differ by less than 0.06 dB.

Reproduce: ``.venv/bin/python -m pytest -q -s tests/physics/test_demosaic_render.py`` or
``lenssim validate --only demosaic``. Quick runs keep these settings (one 512×512 render).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from lenssim.optics import analytic
from lenssim.pipeline import chain
from lenssim.pipeline.cfa import mosaic
from lenssim.pipeline.demosaic import DEMOSAICING_METHODS, cpsnr, demosaic
from lenssim.pipeline.white_balance import apply_gains
from lenssim.scene.loader import scene_from_data
from lenssim.validation.registry import Check, add, compare, say
from lenssim.validation.registry._cache import PerRender

TEST = "tests/physics/test_demosaic_render.py"
AREA = "Demosaicing"
SOURCE = "colour-demosaicing; Malvar, He & Cutler 2004; Menon, Andriani & Calvagno 2007"

PATTERN = "RGGB"
#: Card distance (= focus distance) and the sensor's side; the card side follows from the thin lens.
DISTANCE_M, SENSOR_MM, N_PX = 2.0, 6.4, 512
#: A white texel's radiance, W m⁻² sr⁻¹: the light's irradiance is π times it (Lambertian).
WHITE_RADIANCE = 1.0

#: Menon 2007 over Malvar 2004 on the render, and Malvar over bilinear: the issue's (#12) margin
#: of the ordering. Measured 0.78 dB (Menon − Malvar; 0.60–0.66 dB before #12, over seeds and
#: patterns); the render's slight blur narrows it from 1.6–1.8 dB on the photograph itself.
MENON_OVER_MALVAR_DB = 0.3
#: Issue 12: balancing the mosaic before demosaicing must gain Malvar 2004 and Menon 2007 at least
#: this much over the old order (demosaic, then balance), on the same render. Measured 0.90 and
#: 1.05 dB; an order that did not balance first, or gains applied after interpolation, gains 0.
BALANCE_FIRST_GAIN_MIN_DB = 0.8
#: Bilinear interpolates each channel from its own sites, so per-channel gains commute with it
#: exactly: the two orders differ by rounding only (~1e-13 relative, far below 1e-6 dB).
BILINEAR_UNCHANGED_DB = 1e-6
#: Malvar 2004 over bilinear: issue 4's "at least 3 dB". Measured 4.03 dB balancing first (3.09–3.16
#: dB before #12 over seeds 0, 1, 5 and the four patterns); the render is deterministic for its
#: seed and converged (64 vs 256 spp: < 0.06 dB).
MALVAR_OVER_BILINEAR_DB = 3.0
#: The normalised render against the linear photograph: measured 36.6 dB (the pixel-area blur).
#: Moving the card by a quarter of a pixel gives 33.8 dB, by half a pixel 29.9 dB, making it 1 %
#: too large 22.4 dB, mirroring it 8 dB: the frame is filled, registered and upright.
RENDER_MATCHES_PHOTO_MIN_DB = 34.0
#: The brightest pixel relative to a white diffuser on the axis: measured 0.996. Above 1 + 0.5 %
#: the peak normalisation (or the light) is wrong; below 0.97 the texture's whites are lost.
BRIGHTEST_RANGE = (0.97, 1.005)


def srgb_decode(v: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 sRGB decoding, encoded [0, 1] → linear: what Mitsuba's bitmap does to 8-bit."""
    import colour

    return np.asarray(colour.cctf_decoding(v, function="sRGB"), dtype=float)


def scene(texture_path: str, seed: int = 1) -> dict:
    # Thin lens at focus: the card's side is the sensor's, magnified by focus distance / image distance.
    image_distance_mm = 1.0 / (1.0 / 50.0 - 1.0 / (DISTANCE_M * 1000.0))
    side_m = SENSOR_MM * DISTANCE_M / image_distance_mm
    return {
        "render": {"spp": 64, "seed": seed, "integrator": "direct"},
        "camera": {
            "model": "thin_lens",
            "exposure_s": 0.002,  # white ≈ 6700 e⁻ in red: far from the ADC clip (16 124 e⁻)
            "sensor": {
                "width_mm": SENSOR_MM,
                "resolution": [N_PX, N_PX],
                "cfa": PATTERN,
                "noise": False,
                "dark_current_e_per_s": 0.0,
            },
            "focal_length_mm": 50.0,
            "f_number": 8.0,
            "focus_distance_m": DISTANCE_M,
        },
        "objects": [
            {
                "type": "cube",
                "center": [0.0, 0.0, DISTANCE_M + 0.0005],
                "size": [side_m, side_m, 0.001],
                "rotate": {"axis": [0, 0, 1], "angle_deg": 90},
                "reflectance": {"image": texture_path},
            }
        ],
        "lights": [{"type": "directional", "direction": [0, 0, 1], "irradiance": np.pi * WHITE_RADIANCE}],
        "pipeline": {"demosaic": "menon2007"},
    }


def cpsnr_table(
    reference: np.ndarray, raw2d: np.ndarray, scale: float | np.ndarray = 1.0
) -> dict[str, float]:
    """CPSNR (peak 1) of each method's demosaic of ``raw2d`` against ``reference``, both / ``scale``."""
    return {m: cpsnr(reference / scale, demosaic(raw2d, PATTERN, m) / scale) for m in DEMOSAICING_METHODS}


def with_cfa(camera, cfa: str):
    """The camera with another ``sensor.cfa`` (``"none"``: the full-colour reference)."""
    return camera.model_copy(update={"sensor": camera.sensor.model_copy(update={"cfa": cfa})})


def through_the_chain(raw_dn: np.ndarray, camera, pipeline, geom, method: str = "menon2007"):
    """:func:`chain.process` of a raw frame with the test scene's ``pipeline`` and ``method``."""
    pipeline = pipeline.model_copy(update={"demosaic": method})
    return chain.process(raw_dn, camera, pipeline, geom, spectral_film=False)


_PHOTO: dict = {}
_RENDERED = PerRender()  # keyed by the render callable itself (see _cache)


def astronaut() -> np.ndarray:
    """scikit-image's astronaut photograph (uint8 H×W×3)."""
    if "img" not in _PHOTO:
        from skimage import data

        _PHOTO["img"] = data.astronaut()
    return _PHOTO["img"]


def rendered(render):
    """``(result, camera, white_dn, pipeline)``: the render (once per ``render`` callable) and
    the DN of a white diffuser on the axis (R, G, B)."""
    key = render
    if key not in _RENDERED:
        from lenssim.io.png import write_png_pixels

        tmp = Path(tempfile.mkdtemp(prefix="lenssim-astronaut-"))
        try:
            path = tmp / "astronaut.png"
            write_png_pixels(path, astronaut())
            data = scene(str(path))
            res = render(data)
            loaded = scene_from_data(data)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        camera = loaded.scene.camera
        g = res.geometry
        e_white = analytic.on_axis_irradiance(WHITE_RADIANCE, g.aperture_radius_mm, g.image_distance_mm)
        white_e = chain.electrons_from_render(np.full((1, 1, 3), e_white), camera, g, spectral_film=False)[
            0, 0
        ]
        _RENDERED[key] = (res, camera, camera.sensor.gain * white_e, loaded.scene.pipeline)
    return _RENDERED[key]


def render_is_the_photograph(render, quick):
    res, camera, white_dn, _ = rendered(render)
    reference = camera.sensor.gain * res.sensor.electrons / white_dn
    photo = srgb_decode(astronaut() / 255.0)
    db = cpsnr(photo, reference)
    say(
        f"normalised render vs linear photograph: {db:.2f} dB; brightest pixel {reference.max():.4f} of white"
    )
    return [
        compare(
            "CPSNR of the normalised render vs the linear photograph",
            db,
            tolerance=RENDER_MATCHES_PHOTO_MIN_DB,
            kind="above",
            unit="dB",
        ),
        compare(
            "brightest pixel / white (> 0.97)", reference.max(), tolerance=BRIGHTEST_RANGE[0], kind="above"
        ),
        compare(
            "brightest pixel / white (< 1.005)", reference.max(), tolerance=BRIGHTEST_RANGE[1], kind="below"
        ),
    ]


def cpsnr_order(render, quick):
    res, camera, white_dn, pipeline = rendered(render)
    g = res.geometry
    black = camera.sensor.black_level_dn
    full_colour_raw = camera.sensor.gain * res.sensor.electrons + black
    reference_out = through_the_chain(full_colour_raw, with_cfa(camera, "none"), pipeline, g)
    reference = reference_out.camera_rgb
    gains = np.asarray(reference_out.info["white_balance"]["gains"])
    balanced_white = white_dn * gains
    say(f"\nwhite-balance gains {np.round(gains, 4).tolist()}; balanced white {balanced_white.round(2)} DN")
    # D65 in the RGB stand-in: the gains make the white neutral, so one peak serves all channels.
    neutral = float(np.abs(balanced_white / balanced_white[1] - 1).max())

    after, before = {}, {}
    order_ok = True
    for method in DEMOSAICING_METHODS:
        out = through_the_chain(res.sensor.raw_dn, camera, pipeline, g, method)
        order = out.info["pipeline_order"]
        order_ok &= order.index("white_balance") < order.index("demosaic")
        after[method] = cpsnr(reference / balanced_white, out.camera_rgb / balanced_white)
        old_order = apply_gains(demosaic(res.sensor.raw_dn - black, PATTERN, method), gains)
        before[method] = cpsnr(reference / balanced_white, old_order / balanced_white)

    photo = astronaut() / 255.0
    rows = {
        "photograph, sRGB-encoded": cpsnr_table(photo, mosaic(photo, PATTERN)),
        "photograph, linear light": cpsnr_table(srgb_decode(photo), mosaic(srgb_decode(photo), PATTERN)),
        "render, before #12": before,
        "render, the chain": after,
    }
    say(f"{'CPSNR, dB':26}" + "  ".join(f"{m:>10}" for m in DEMOSAICING_METHODS))
    for name, row in rows.items():
        say(f"{name:26}" + "  ".join(f"{row[m]:10.2f}" for m in DEMOSAICING_METHODS))
    say(f"{'gain':26}" + "  ".join(f"{after[m] - before[m]:10.3f}" for m in DEMOSAICING_METHODS))
    records = [
        compare(
            f"Menon − Malvar (CPSNR {after['bilinear']:.2f} / {after['malvar2004']:.2f} / "
            f"{after['menon2007']:.2f} dB)",
            after["menon2007"] - after["malvar2004"],
            tolerance=MENON_OVER_MALVAR_DB,
            kind="above",
            unit="dB",
        )
    ]
    records += [
        compare(
            f"{m}: gain of balancing first (≥ {BALANCE_FIRST_GAIN_MIN_DB} dB)",
            after[m] - before[m],
            tolerance=BALANCE_FIRST_GAIN_MIN_DB - 1e-12,
            kind="above",
            unit="dB",
        )
        for m in ("malvar2004", "menon2007")
    ]
    records += [
        compare(
            "bilinear: both orders agree",
            abs(after["bilinear"] - before["bilinear"]),
            tolerance=BILINEAR_UNCHANGED_DB,
            kind="below",
            unit="dB",
        ),
        compare(
            "Malvar − bilinear (≥ 3 dB)",
            after["malvar2004"] - after["bilinear"],
            tolerance=max(MALVAR_OVER_BILINEAR_DB, MENON_OVER_MALVAR_DB),
            kind="above",
            unit="dB",
        ),
        compare("balanced white neutral across channels", neutral, tolerance=1e-12, kind="below"),
        compare("the chain balances before it demosaics", float(order_ok), tolerance=0.5, kind="above"),
    ]
    return records


add(
    Check(
        name="demosaic.render-is-the-photograph",
        area=AREA,
        quantity="the 512×512 render of the astronaut card vs the linear photograph",
        formula="CPSNR (peak = a white diffuser on axis)",
        source=SOURCE,
        tolerance="> 34 dB (a quarter-pixel shift gives 33.8 dB); brightest pixel 0.97–1.005 of white",
        test=TEST,
        fn=render_is_the_photograph,
    )
)
add(
    Check(
        name="demosaic.cpsnr-order",
        area=AREA,
        quantity="demosaicing CPSNR of the rendered photograph (bilinear / Malvar / Menon), balance first",
        formula="CPSNR vs the full-colour render through the same chain",
        source=SOURCE,
        tolerance="Menon > Malvar + 0.3 dB, Malvar ≥ bilinear + 3 dB, balancing first ≥ +0.8 dB "
        "(issues 4, 12)",
        test=TEST,
        fn=cpsnr_order,
    )
)
