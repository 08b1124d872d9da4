"""An existing Mitsuba scene through lenssim's camera (``docs/scene-format.md``, Mitsuba scenes).

The Cornell box of ``scenes/xml/cornell_box.xml`` (millimetres, ``unit_m: 0.001``) is rendered
three ways: by Mitsuba itself from the XML file (its own ``perspective`` sensor), and by lenssim
with ``camera.match_scene_sensor`` (the sensor becomes a pinhole of the same pose, field of view
and resolution) in radiance mode and in irradiance mode.

- Radiance mode must equal Mitsuba's render within Monte Carlo noise, for the file's
  ``perspective`` sensor and for the same file with a ``thinlens`` (aperture radius 40 mm, focus
  1.1 m, which becomes a lenssim ``thin_lens``): per 8×8 block,
  z = mean(lenssim − Mitsuba)/σ with σ from two lenssim seeds, the method of the built-in
  cross-checks (:mod:`lenssim.validation.registry.crosscheck`): max |z| < 5 (~1e-4 chance of
  failing over 144 blocks) and rms z in [0.6, 1.6]; a one-pixel shift of Mitsuba's image must
  fail.
- Irradiance mode, with a hole of diameter d small enough that its blur is 0.05 px, must scale by
  the exact disc law per pixel: E = F(ρ)·L with F(ρ) = ``disc_irradiance(1, d/2, v, ρ)``
  (docs/physics.md, Radiometry), ρ the pixel centre's distance from the axis on the film. The same
  z-test compares E/F with the radiance render; dividing by the on-axis F(0) alone (no cos⁴-like
  fall-off) must fail.

The z-scores are normalised by the renders' own noise, so the tolerance holds at any spp; quick
runs keep 64 spp (96×96 renders) and leave out the thinlens variant of the file (the built-in
cross-check compares lenssim's thin lens with Mitsuba's ``thinlens`` in every run). Mitsuba's
own render of the file is made in the variant the lenssim render just used (Mitsuba is imported
only inside the check).
"""

from __future__ import annotations

import shutil
import tempfile
from functools import partial
from pathlib import Path

import numpy as np

from lenssim.optics.analytic import disc_irradiance
from lenssim.validation.registry import Check, add, compare, say
from lenssim.validation.registry._cache import PerRender
from lenssim.validation.registry.crosscheck import z_scores  # the same block z-scores (8 px)

XML = Path(__file__).resolve().parents[3] / "scenes" / "xml" / "cornell_box.xml"
RES, SPP, MAX_DEPTH = 96, 64, 4
MAX_Z = 5.0
#: Hole diameter for the irradiance check: blur d·(z + v)/z ≈ 0.02 mm = 0.05 px at a 0.375 mm pitch.
HOLE_MM = 0.02
AREA = "Mitsuba XML scenes"
TEST = "tests/physics/test_xml_equivalence.py"
SOURCE = "Mitsuba 3's own render of scenes/xml/cornell_box.xml; docs/scene-format.md (Mitsuba scenes)"

#: The thinlens variant of the file: blur c = R·|z − d_f|·W/(z·d_f·tan(fov_x/2)) of 1–2 px on the
#: blocks and the back wall (docs/physics.md, Thin lens).
THINLENS = (
    '<sensor type="thinlens">\n<float name="aperture_radius" value="40"/>\n'
    '<float name="focus_distance" value="1100"/>'
)
SENSORS = {"perspective": "pinhole", "thinlens": "thin_lens"}


def xml_scene(radiometry: str = "radiance", xml: Path = XML, **camera) -> dict:
    return {
        "name": "cornell_xml",
        "mitsuba_scene": {
            "file": str(xml),
            "unit_m": 0.001,
            "parameters": {"res": RES, "max_depth": MAX_DEPTH, "spp": SPP},
        },
        "render": {"spp": SPP, "seed": 0},
        "camera": {"match_scene_sensor": True, "radiometry": radiometry, **camera},
    }


def summary(z) -> tuple[float, float]:
    noisy = z != 0
    return float(np.abs(z).max()), float(np.sqrt(np.mean(z[noisy] ** 2)))


_RADIANCE = PerRender()  # keyed by the render callable itself (see _cache)


def radiance_render(render):
    """lenssim's radiance render of the file (seed 0), once per ``render`` callable: both checks
    compare with it."""
    key = render
    if key not in _RADIANCE:
        _RADIANCE[key] = render(xml_scene())
    return _RADIANCE[key]


def mitsuba_render(xml: Path, variant: str) -> np.ndarray:
    """Mitsuba's own render of the file, in the variant the lenssim render just used."""
    from lenssim.rendering.renderer import render_mitsuba_file

    return render_mitsuba_file(xml, variant, SPP, 2, res=str(RES), max_depth=str(MAX_DEPTH), spp=str(SPP))


def z_records(z, shifted_zmax, against: str, shifted_what: str):
    zmax, rms = summary(z)
    return [
        compare(f"max |z| over {z.size} blocks vs {against}", zmax, tolerance=MAX_Z, kind="below"),
        compare("rms z (> 0.6)", rms, tolerance=0.6, kind="above"),
        compare("rms z (< 1.6)", rms, tolerance=1.6, kind="below"),
        compare(f"max |z| {shifted_what} (must exceed 5)", shifted_zmax, tolerance=MAX_Z, kind="above"),
    ]


def radiance_equals_mitsuba(render, quick, *, sensor):
    model = SENSORS[sensor]
    tmp = None
    try:
        if sensor == "perspective":
            xml = XML
            first = radiance_render(render)
        else:
            tmp = Path(tempfile.mkdtemp(prefix="lenssim-xml-"))
            xml = tmp / "cornell_box_thinlens.xml"
            xml.write_text(XML.read_text().replace('<sensor type="perspective">', THINLENS))
            first = render(xml_scene(xml=xml))
        ours0 = first.image.astype(float)
        ours1 = render(xml_scene(xml=xml), "render.seed=1").image.astype(float)
        theirs = mitsuba_render(xml, first.variant)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    z = z_scores(ours0, ours1, theirs)
    zmax, rms = summary(z)
    say(
        f"XML Cornell box ({sensor}), lenssim (match_scene_sensor, radiance) vs Mitsuba: max |z| = "
        f"{zmax:.2f}, rms z = {rms:.2f} over {z.size} blocks; mean ratio {ours0.mean() / theirs.mean():.4f}"
    )
    shifted = summary(z_scores(ours0, ours1, np.roll(theirs, 1, axis=1)))[0]
    matched = first.geometry.model == model and tuple(first.geometry.resolution) == (RES, RES)
    return [
        *z_records(z, shifted, f"Mitsuba's {sensor} render", "against a 1-px shifted Mitsuba render"),
        compare(
            f"the file's {sensor} sensor became a lenssim {model} at {RES}×{RES}",
            float(matched),
            tolerance=0.5,
            kind="above",
        ),
    ]


def irradiance_disc_law(render, quick):
    radiance = radiance_render(render)
    cam = {"aperture_diameter_mm": HOLE_MM}
    # Seeds other than the radiance render's (0), so that the two estimates are independent.
    irr0 = render(xml_scene("irradiance", **cam), "render.seed=2")
    irr1 = render(xml_scene("irradiance", **cam), "render.seed=3")
    geom = irr0.geometry
    u, v = np.meshgrid(np.arange(RES), np.arange(RES))
    rho_mm = geom.pixel_pitch_mm[0] * np.hypot(u - geom.K[0, 2], v - geom.K[1, 2])
    a_mm, v_mm = HOLE_MM / 2.0, geom.image_distance_mm
    factor = disc_irradiance(1.0, a_mm, v_mm, rho_mm)[..., None]
    e0, e1 = irr0.image / factor, irr1.image / factor
    z = z_scores(e0, e1, radiance.image.astype(float))
    zmax, rms = summary(z)
    corner = float(factor[0, 0, 0] / factor[RES // 2, RES // 2, 0])
    say(
        f"irradiance / disc law vs radiance: max |z| = {zmax:.2f}, rms z = {rms:.2f}; "
        f"F(0) = {float(disc_irradiance(1.0, a_mm, v_mm, 0.0)):.4g} sr, corner/centre F = {corner:.4f}"
    )
    # Without the per-pixel fall-off (one on-axis factor for every pixel) the check fails.
    flat = disc_irradiance(1.0, a_mm, v_mm, 0.0)
    flat_zmax = summary(z_scores(irr0.image / flat, irr1.image / flat, radiance.image.astype(float)))[0]
    return z_records(z, flat_zmax, "the radiance render", "with the on-axis F(0) for every pixel")


for _sensor, _model in SENSORS.items():
    add(
        Check(
            name=f"xml.radiance[{_sensor}]",
            area=AREA,
            quantity=f"Cornell box XML, match_scene_sensor ({_sensor} → {_model}), radiance mode"
            + (" (aperture 40 mm, focus 1.1 m)" if _sensor == "thinlens" else ""),
            formula="Mitsuba's render of the file, within MC noise (8×8 block z, σ from two seeds)",
            source=SOURCE,
            tolerance="|z| < 5 (chance failure ~1e-4 over 144 blocks), rms 0.6–1.6; a 1-px shift must fail",
            test=TEST,
            fn=partial(radiance_equals_mitsuba, sensor=_sensor),
            quick=(
                "same settings as the full run"
                if _sensor == "perspective"
                else "full run only; --quick runs the file's own perspective sensor (and "
                "crosscheck[thin_lens-thinlens] compares the thin lens with Mitsuba's thinlens)"
            ),
            full_only=_sensor != "perspective",
        )
    )
add(
    Check(
        name="xml.irradiance-disc-law",
        area=AREA,
        quantity="Cornell box XML in irradiance mode (d = 0.02 mm) / F(ρ) vs the radiance render",
        formula="E = F(ρ)·L, F = analytic.disc_irradiance(1, d/2, v, ρ)",
        source="docs/physics.md (Radiometry): exact irradiance of a uniform disc",
        tolerance="|z| < 5, rms 0.6–1.6; dividing by F(0) alone must fail",
        test=TEST,
        fn=irradiance_disc_law,
    )
)
