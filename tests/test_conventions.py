"""Conventions, pinned (as poppy's ``test_sign_conventions.py`` does).

Camera frame x right, y down, z forward (OpenCV); pixel (u, v) = (column, row) with the centre of
the top-left pixel at (0, 0); a physical camera's optical axis meets the sensor centre,
cx = (W − 1)/2, cy = (H − 1)/2; ``up`` is the world direction that appears up in the image;
a rectangle's width runs along world +x projected onto its plane (world +z when the normal is
along x), its height along normal × width.
"""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.scene.to_mitsuba import _frame
from lenssim.validation.measure import blob_centroids

W, H = 64, 48


def pinhole(objects, pose=None):
    cam = {
        "model": "pinhole",
        "focal_length_mm": 20.0,
        "radiometry": "radiance",
        "sensor": {"width_mm": 12.8, "resolution": [W, H]},
    }
    if pose:
        cam["pose"] = pose
    return {"render": {"spp": 64, "integrator": "direct"}, "camera": cam, "objects": objects}


def blob(center, r=0.02):
    return {"type": "sphere", "center": center, "radius": r, "emission": 1.0}


def test_optical_axis_meets_sensor_centre(render_scene):
    res = render_scene(pinhole([blob([0, 0, 2.0])]))
    K = res.geometry.K
    assert (K[0, 2], K[1, 2]) == ((W - 1) / 2, (H - 1) / 2)
    ((u, v),) = blob_centroids(res.image, [(K[0, 2], K[1, 2])], window_px=6)
    assert (u, v) == pytest.approx(((W - 1) / 2, (H - 1) / 2), abs=0.05)


def test_camera_x_is_right_and_y_is_down(render_scene):
    res = render_scene(pinhole([blob([0.3, 0, 2.0]), blob([0, 0.2, 2.0])]))
    cx, cy = res.geometry.K[0, 2], res.geometry.K[1, 2]
    expected = res.geometry.project(np.array([[0.3, 0, 2.0], [0, 0.2, 2.0]]))
    assert expected[0, 0] > cx + 5 and expected[1, 1] > cy + 5
    got = blob_centroids(res.image, expected, window_px=5)
    assert np.allclose(got, expected, atol=0.1)
    # and nothing at the mirrored positions
    assert res.image[int(round(cy)), int(round(2 * cx - expected[0, 0]))].max() == 0


def test_up_vector_appears_up(render_scene):
    pose = {"position": [0, 0, 0], "look_at": [0, 0, 1], "up": [0, 1, 0]}  # world +y up
    res = render_scene(pinhole([blob([0, 0.2, 2.0])], pose))
    ((u, v),) = res.geometry.project(np.array([[0, 0.2, 2.0]]))
    assert v < res.geometry.K[1, 2] - 5  # above the centre row
    assert res.image[int(round(v)), int(round(u))].max() > 0.5


def test_pixel_origin_is_top_left_pixel_centre(render_scene):
    """The sphere projecting to the centre of pixel (3, 5) lights pixel column 3, row 5 most."""
    res = render_scene(pinhole([]))
    g = res.geometry
    target = np.array([3.0, 5.0, 1.0])
    ray = np.linalg.solve(g.K, target)
    p = ray * 2.0 / ray[2]
    res = render_scene(pinhole([blob(p.tolist(), r=0.004)]))
    img = res.image[..., 0]
    row, col = np.unravel_index(img.argmax(), img.shape)
    assert (col, row) == (3, 5)


def test_rectangle_axes():
    f = _frame([0, 0, -1])
    assert np.allclose(f[:, 0], [1, 0, 0])  # width along world +x
    assert np.allclose(f[:, 1], np.cross([0, 0, -1], [1, 0, 0]))  # height = normal × width
    g = _frame([1, 0, 0])
    assert np.allclose(g[:, 0], [0, 0, 1])  # normal along x: width along world +z
    assert np.allclose(g[:, 2], [1, 0, 0])


def test_image_texture_on_a_rectangle_is_upright(render_scene, tmp_path):
    """A 2×2 texture (top row red, green; bottom row blue, white) on a rectangle facing the
    camera appears as it does in an image viewer: red at the top left."""
    from PIL import Image

    tex = tmp_path / "quad.png"
    Image.fromarray(np.array([[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 255]]], np.uint8)).save(
        tex
    )
    rect = {
        "type": "rectangle",
        "center": [0, 0, 2.0],
        "size": [1.2, 0.9],
        "normal": [0, 0, -1],
        "reflectance": {"image": str(tex)},
    }
    scene = pinhole([rect])
    scene["lights"] = [{"type": "constant", "radiance": 1.0}]
    res = render_scene(scene)
    img = res.image
    quad = {
        name: img[v, u]
        for name, (u, v) in {
            "tl": (W // 2 - 8, H // 2 - 8),
            "tr": (W // 2 + 8, H // 2 - 8),
            "bl": (W // 2 - 8, H // 2 + 8),
            "br": (W // 2 + 8, H // 2 + 8),
        }.items()
    }
    assert np.argmax(quad["tl"]) == 0 and np.argmax(quad["tr"]) == 1 and np.argmax(quad["bl"]) == 2
    assert quad["br"].min() > 0.5


def test_code_and_docs_cite_only_files_inside_the_repository():
    """Citations point inside the repository (docs/physics.md, docs/contributing.md...): every
    ``docs/*.md`` named in the package, the tests or the docs exists, and nothing names the
    project's shared folder or its upper-case documents outside the repository."""
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    files = [*root.glob("lenssim/**/*.py"), *root.glob("tests/**/*.py"), *root.glob("docs/*.md")]
    files.append(root / "README.md")
    outside = re.compile(r"shared/|PHYSICS\.md|CONVENTIONS\.md|\.\./")
    this = Path(__file__).resolve()
    problems = []
    for f in files:
        text = f.read_text(encoding="utf-8")
        if f.resolve() != this and outside.search(text):
            problems.append(f"{f.relative_to(root)} cites outside the repository")
        for name in re.findall(r"docs/[\w.-]+\.md", text):
            if not (root / name).is_file():
                problems.append(f"{f.relative_to(root)} cites missing {name}")
    assert not problems, problems
