"""Homography estimation and rectification on renders (docs/calibration.md, "Homographies").

scenes/homography.yaml renders a planar target from 43° off its normal; the same scene with a
fronto-parallel pose is the reference. The target's four corners are measured in both renders
(edges fitted at half the frame's brightness, neighbouring edge lines intersected), H is
estimated from the four pairs by the normalised DLT (lenssim.calibration.homography_dlt), and the
tilted render warped by H (bilinear) is compared with the reference inside the target.

Tolerances: PSNR ≥ 30 dB (the issue's). The texture's blobs are ≥ 25 texels wide, so bilinear
resampling of the foreshortened view loses little; the corners are measured to ~0.05 px, which
moves the warped texture by far less than a texel. The plane-induced homography from the true
poses, H = K [r₁ r₂ t]_ref · (K [r₁ r₂ t]_tilted)⁻¹, must map the measured corners to within
0.25 px (two corner measurements of ~0.05–0.1 px each, with margin), and the fronto-parallel
corners must lie within 0.25 px of their projections. Without rectification the views must
differ (PSNR < 20 dB: the check can fail).

Quick runs keep these settings (two 640×480 renders at 16 spp, under a second).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lenssim import geometry
from lenssim.validation.projective import psnr_db, quad_corners, quad_mask, warp_homography
from lenssim.validation.registry import Check, add, compare, say

ROOT = Path(__file__).resolve().parents[3]
SCENE = ROOT / "scenes" / "homography.yaml"
FRONTO = "camera.pose={position: [0, 0, -1.0], look_at: [0, 0, 0], up: [0, -1, 0]}"
PSNR_MIN_DB = 30.0
UNRECTIFIED_MAX_DB = 20.0
CORNER_TOL_PX = 0.25
INSET_PX = 4.0  # "inside the target": the mask keeps 4 px from its black surround
TEST = "tests/physics/test_homography.py"
SOURCE = (
    "Hartley & Zisserman §4.1–4.4 (normalised DLT), §13.1 (plane-induced homography); docs/calibration.md"
)


def plane_homography(geom, board_frame, center):
    """H mapping board-plane coordinates (x, y, 1) to pixels: K [R f₁, R f₂, R c + t]."""
    R, t = geom.R, geom.t
    return geom.K @ np.column_stack([R @ board_frame[:, 0], R @ board_frame[:, 1], R @ center + t])


def rectified_matches_fronto(render, quick):
    from lenssim.calibration import homography_dlt
    from lenssim.scene.loader import load_scene
    from lenssim.scene.to_mitsuba import _frame

    tilted_scene = load_scene(SCENE)
    fronto_scene = load_scene(SCENE, [FRONTO])
    data = [s.scene.model_dump(mode="python", exclude_unset=True) for s in (tilted_scene, fronto_scene)]
    for d, s in zip(data, (tilted_scene, fronto_scene), strict=True):
        d["objects"][0]["reflectance"]["image"] = str(s.resolve_path(s.scene.objects[0].reflectance.image))
    tilted, fronto = (render(d).image for d in data)

    c_tilted, c_fronto = quad_corners(tilted), quad_corners(fronto)
    H = homography_dlt(c_tilted, c_fronto)

    obj = tilted_scene.scene.objects[0]
    frame, center = _frame(obj.normal), np.asarray(obj.center, dtype=float)
    H_true = plane_homography(fronto_scene.geometry(), frame, center) @ np.linalg.inv(
        plane_homography(tilted_scene.geometry(), frame, center)
    )
    mapped = geometry.from_homogeneous(geometry.to_homogeneous(c_tilted) @ H_true.T)
    corner_err = float(np.linalg.norm(mapped - c_fronto, axis=1).max())
    w, h = obj.size
    true_fronto = fronto_scene.geometry().project(
        center + np.array([[-w, -h, 0], [w, -h, 0], [w, h, 0], [-w, h, 0]]) / 2 @ frame.T
    )
    nearest = float(max(np.linalg.norm(true_fronto - c, axis=1).min() for c in c_fronto))
    say(
        f"corners: fronto-parallel corners within {nearest:.4f} px of their projections; the "
        f"true-pose homography maps the tilted corners onto them within {corner_err:.3f} px"
    )

    shape = fronto.shape[:2]
    rectified = warp_homography(tilted, H, shape)
    mask = quad_mask(shape, c_fronto, INSET_PX)
    psnr = psnr_db(rectified, fronto, mask)
    unrectified = psnr_db(tilted, fronto, mask)
    say(
        f"rectified vs fronto-parallel render: PSNR {psnr:.2f} dB over {mask.sum()} px "
        f"(unrectified {unrectified:.1f} dB)"
    )
    return [
        compare(
            "PSNR of the rectified view vs the fronto-parallel render (≥ 30 dB)",
            psnr,
            tolerance=PSNR_MIN_DB - 1e-12,
            kind="above",
            unit="dB",
        ),
        compare(
            "true-pose homography vs the measured corners (max)",
            corner_err,
            analytic=0.0,
            tolerance=CORNER_TOL_PX,
            kind="abs",
            unit="px",
            formula="H = K[r₁ r₂ t]_ref · (K[r₁ r₂ t]_tilted)⁻¹",
        ),
        compare(
            "fronto-parallel corners vs their projections (max)",
            nearest,
            analytic=0.0,
            tolerance=CORNER_TOL_PX,
            kind="abs",
            unit="px",
            formula="u ~ K[R|t]X",
        ),
        compare(
            "PSNR without rectification (must stay < 20 dB)",
            unrectified,
            tolerance=UNRECTIFIED_MAX_DB,
            kind="below",
            unit="dB",
        ),
    ]


add(
    Check(
        name="homography.rectification",
        area="Vanishing points and homographies",
        quantity="a 43° view of a planar target rectified by the DLT homography of its corners",
        formula="warp by H (normalised DLT of four corners) = the fronto-parallel render",
        source=SOURCE,
        tolerance="PSNR ≥ 30 dB (the issue's); corners 0.25 px (two ~0.05–0.1 px measurements); "
        "unrectified < 20 dB",
        test=TEST,
        fn=rectified_matches_fronto,
    )
)
