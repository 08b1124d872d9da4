"""Renders through a real lens (camera model lens_system) against exact ray traces and oracles.

docs/physics.md, "Real lens systems". Each test renders small crops of the film (Mitsuba's film
crop: the camera traces only the rays of those pixels) around where the traced optics says the
light lands, and compares a measurement with lenssim's numpy tracer (the same real-ray step the
plugin runs in drjit) or with rayoptics.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lenssim.optics import lens_trace as lt
from lenssim.optics.diffraction import RGB_WAVELENGTHS_NM

W, H = 720, 480
SENSOR_MM = 36.0
PITCH_MM = SENSOR_MM / W
#: A far point source: a sphere of radius 0.5 m at 1 km, 5e-4 rad, half a pixel of 50 µm at
#: f = 50 mm. Its disc blurs the spot symmetrically and moves the centroid only by the curvature
#: of the spot centroid across 0.5 px (distortion: below 1e-3 px).
FAR_M = 1000.0
SOURCE_RADIUS_M = 0.5
#: Samples per pixel of the crops: at 8192 spp (a third per channel) a channel's centroid over a
#: 16-px window scatters by ≲ 0.03 px (two seeds), well inside CENTROID_PX.
CENTROID_SPP = 8192
#: The issue's bound for rendered spot centroids against the traced spot diagram.
CENTROID_PX = 0.1


def _scene(lens_file: str, objects, **camera) -> dict:
    cam = {
        "model": "lens_system",
        "lens": {"file": lens_file},
        "sensor": {"width_mm": SENSOR_MM, "resolution": [W, H]},
        "pose": {"position": [0, 0, 0], "look_at": [0, 0, 1], "up": [0, -1, 0]},
    }
    cam.update(camera)
    return {
        "name": "lens_test",
        "render": {"spp": 16, "seed": 0, "integrator": "direct"},
        "camera": cam,
        "objects": objects,
        "lights": [],
    }


def _render_crops(data: dict, crops, spp: int, variant: str) -> list[np.ndarray]:
    """Render film crops (u0, v0, w, h) of a scene; each an (h, w, 3) irradiance array."""
    import mitsuba as mi

    from lenssim.camera import plugin
    from lenssim.scene import to_mitsuba
    from lenssim.scene.loader import scene_from_data

    mi.set_variant(variant)
    plugin.register()
    loaded = scene_from_data(data)
    geom = loaded.geometry()
    out = []
    for u0, v0, w, h in crops:
        d = to_mitsuba.scene_dict(geom, loaded, spp)
        d["sensor"]["film"].update(
            {"crop_offset_x": int(u0), "crop_offset_y": int(v0), "crop_width": int(w), "crop_height": int(h)}
        )
        img = np.asarray(mi.render(mi.load_dict(d), seed=1), dtype=np.float64)
        out.append(img)
    return out, geom


def _centroid(img: np.ndarray, u0: int, v0: int) -> tuple[float, float]:
    vs, us = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    s = img.sum()
    return float((img * us).sum() / s + u0), float((img * vs).sum() / s + v0)


def _lens_camera(geom):
    return geom.lens


def _spot_px(cam: lt.LensCamera, source_cam_m, wavelength_nm: float, grid: int = 301):
    """The exact spot diagram in pixels (u, v) for a source at a camera-frame position (m)."""
    x, y, z = (1000.0 * v for v in source_cam_m)
    source_lens = (x, y, cam.entrance_pupil_z_mm - z)
    sx, sy = lt.spot_diagram_mm(cam, source_lens, cam.indices_at(wavelength_nm), grid=grid)
    return (W - 1) / 2 - sx / PITCH_MM, (H - 1) / 2 - sy / PITCH_MM


def _windowed_centroid(u, v, u0, v0, box):
    """Centroid of the spot's rays that land in the crop [u0 − ½, u0 + box − ½) × … (as rendered)."""
    keep = (u >= u0 - 0.5) & (u < u0 + box - 0.5) & (v >= v0 - 0.5) & (v < v0 + box - 0.5)
    return float(u[keep].mean()), float(v[keep].mean())


@pytest.mark.parametrize("field", [0.0, 0.45, 0.9])
def test_far_point_centroids_match_the_traced_spot_diagram(variant, field):
    """Double Gauss at full aperture (f/2), focused at infinity: the rendered centroid of a far
    point, per colour channel (each channel's rays carry its stand-in wavelength), lies within
    0.1 px of the centroid of the exact spot diagram (301² rays, every clear aperture)."""
    angle = math.radians(field * 19.0)  # half the horizontal field is 19.8°
    src = [FAR_M * math.sin(angle), 0.0, FAR_M * math.cos(angle)]
    data = _scene(
        "double_gauss_50mm", [{"type": "sphere", "center": src, "radius": SOURCE_RADIUS_M, "emission": 1e3}]
    )
    from lenssim.scene.loader import scene_from_data

    cam = scene_from_data(data).geometry().lens
    spots = [_spot_px(cam, src, wl) for wl in RGB_WAVELENGTHS_NM]
    u_c, v_c = float(spots[1][0].mean()), float(spots[1][1].mean())
    box = 16
    u0, v0 = int(round(u_c)) - box // 2, int(round(v_c)) - box // 2
    expected = [_windowed_centroid(u, v, u0, v0, box) for u, v in spots]
    (img,), _ = _render_crops(data, [(u0, v0, box, box)], CENTROID_SPP, variant)
    worst = 0.0
    for ch, (eu, ev) in enumerate(expected):
        mu, mv = _centroid(img[..., ch], u0, v0)
        err = math.hypot(mu - eu, mv - ev)
        worst = max(worst, err)
        print(
            f"field {field:.2f} ch {ch}: rendered ({mu:.3f}, {mv:.3f}) "
            f"traced ({eu:.3f}, {ev:.3f}) err {err:.3f} px"
        )
    assert worst < CENTROID_PX
