"""An existing Mitsuba scene through lenssim's camera (``docs/scene-format.md``, Mitsuba scenes).

The Cornell box of ``scenes/xml/cornell_box.xml`` (millimetres, ``unit_m: 0.001``) is rendered
three ways: by Mitsuba itself from the XML file (its own ``perspective`` sensor), and by lenssim
with ``camera.match_scene_sensor`` (the sensor becomes a pinhole of the same pose, field of view
and resolution) in radiance mode and in irradiance mode.

- Radiance mode must equal Mitsuba's render within Monte Carlo noise, for the file's
  ``perspective`` sensor and for the same file with a ``thinlens`` (aperture radius 40 mm, focus
  1.1 m, which becomes a lenssim ``thin_lens``): per 8×8 block,
  z = mean(lenssim − Mitsuba)/σ with σ from two lenssim seeds, the method of
  ``tests/physics/test_builtin_crosscheck.py``: max |z| < 5 (~1e-4 chance of failing over 144
  blocks) and rms z in [0.6, 1.6]; a one-pixel shift of Mitsuba's image must fail.
- Irradiance mode, with a hole of diameter d small enough that its blur is 0.05 px, must scale by
  the exact disc law per pixel: E = F(ρ)·L with F(ρ) = ``disc_irradiance(1, d/2, v, ρ)``
  (docs/physics.md, Radiometry), ρ the pixel centre's distance from the axis on the film. The same
  z-test compares E/F with the radiance render; dividing by the on-axis F(0) alone (no cos⁴-like
  fall-off) must fail.
"""

from __future__ import annotations

from pathlib import Path

import mitsuba as mi
import numpy as np
import pytest

from lenssim.optics.analytic import disc_irradiance
from lenssim.validation.measure import block_means

XML = Path(__file__).resolve().parents[2] / "scenes" / "xml" / "cornell_box.xml"
RES, SPP, MAX_DEPTH = 96, 64, 4
BLOCK = 8
MAX_Z = 5.0
#: Hole diameter for the irradiance check: blur d·(z + v)/z ≈ 0.02 mm = 0.05 px at a 0.375 mm pitch.
HOLE_MM = 0.02


#: The thinlens variant of the file: blur c = R·|z − d_f|·W/(z·d_f·tan(fov_x/2)) of 1–2 px on the
#: blocks and the back wall (docs/physics.md, Thin lens).
THINLENS = (
    '<sensor type="thinlens">\n<float name="aperture_radius" value="40"/>\n'
    '<float name="focus_distance" value="1100"/>'
)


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


def z_scores(ours0, ours1, other):
    diff = block_means((ours0 - other).mean(-1), BLOCK)
    noise = np.sqrt(block_means(((ours0 - ours1) ** 2).mean(-1), BLOCK) / BLOCK**2)
    quiet = noise == 0
    z = np.divide(diff, noise, out=np.zeros_like(diff), where=~quiet)
    z[quiet & (np.abs(diff) > 1e-6)] = np.inf
    return z


def summary(z) -> tuple[float, float]:
    noisy = z != 0
    return float(np.abs(z).max()), float(np.sqrt(np.mean(z[noisy] ** 2)))


@pytest.fixture(scope="module")
def thinlens_xml(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("xml") / "cornell_box_thinlens.xml"
    path.write_text(XML.read_text().replace('<sensor type="perspective">', THINLENS))
    return path


@pytest.fixture(scope="module")
def radiance(render_scene):
    return render_scene(xml_scene())


def mitsuba_render(xml: Path, variant: str) -> np.ndarray:
    """Mitsuba's own render of the file, in the variant the lenssim render just used."""
    assert mi.variant() == variant
    scene = mi.load_file(str(xml), res=str(RES), max_depth=str(MAX_DEPTH), spp=str(SPP))
    return np.array(mi.render(scene, spp=SPP, seed=2), dtype=float)


@pytest.mark.parametrize("sensor, model", [("perspective", "pinhole"), ("thinlens", "thin_lens")])
def test_radiance_mode_equals_mitsubas_render_of_the_xml(render_scene, radiance, thinlens_xml, sensor, model):
    xml = XML if sensor == "perspective" else thinlens_xml
    first = radiance if sensor == "perspective" else render_scene(xml_scene(xml=xml))
    ours0 = first.image.astype(float)
    ours1 = render_scene(xml_scene(xml=xml), "render.seed=1").image.astype(float)
    theirs = mitsuba_render(xml, first.variant)
    assert first.geometry.model == model and first.geometry.resolution == (RES, RES)
    z = z_scores(ours0, ours1, theirs)
    zmax, rms = summary(z)
    print(
        f"XML Cornell box ({sensor}), lenssim (match_scene_sensor, radiance) vs Mitsuba: max |z| = "
        f"{zmax:.2f}, rms z = {rms:.2f} over {z.size} blocks; mean ratio {ours0.mean() / theirs.mean():.4f}"
    )
    assert zmax < MAX_Z
    assert 0.6 < rms < 1.6
    assert summary(z_scores(ours0, ours1, np.roll(theirs, 1, axis=1)))[0] > MAX_Z


def test_irradiance_mode_scales_by_the_exact_disc_law(render_scene, radiance):
    cam = {"aperture_diameter_mm": HOLE_MM}
    # Seeds other than the radiance render's (0), so that the two estimates are independent.
    irr0 = render_scene(xml_scene("irradiance", **cam), "render.seed=2")
    irr1 = render_scene(xml_scene("irradiance", **cam), "render.seed=3")
    geom = irr0.geometry
    u, v = np.meshgrid(np.arange(RES), np.arange(RES))
    rho_mm = geom.pixel_pitch_mm[0] * np.hypot(u - geom.K[0, 2], v - geom.K[1, 2])
    a_mm, v_mm = HOLE_MM / 2.0, geom.image_distance_mm
    factor = disc_irradiance(1.0, a_mm, v_mm, rho_mm)[..., None]
    e0, e1 = irr0.image / factor, irr1.image / factor
    z = z_scores(e0, e1, radiance.image.astype(float))
    zmax, rms = summary(z)
    corner = float(factor[0, 0, 0] / factor[RES // 2, RES // 2, 0])
    print(
        f"irradiance / disc law vs radiance: max |z| = {zmax:.2f}, rms z = {rms:.2f}; "
        f"F(0) = {float(disc_irradiance(1.0, a_mm, v_mm, 0.0)):.4g} sr, corner/centre F = {corner:.4f}"
    )
    assert zmax < MAX_Z
    assert 0.6 < rms < 1.6
    # Without the per-pixel fall-off (one on-axis factor for every pixel) the check fails.
    flat = disc_irradiance(1.0, a_mm, v_mm, 0.0)
    assert summary(z_scores(irr0.image / flat, irr1.image / flat, radiance.image.astype(float)))[0] > MAX_Z
