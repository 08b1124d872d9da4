"""Same scene + seed gives the same image, also for scenes with several glowing meshes (attack3 #1).

Mitsuba 3.9's ``merge_meshes`` load transform (on by default) hands the scene its mesh groups in
the order of a ``std::unordered_map`` keyed by BSDF/emitter *addresses* (``src/shapes/merge.cpp``),
so the order of the area emitters, and with it which emitter each light sample picks, changed from
load to load: another, equally valid Monte Carlo image for the same seed. lenssim loads every scene
with ``optimize=False`` (:data:`lenssim.rendering.variant.SCENE_LOAD_KWARGS`).

Sizing. With Mitsuba's defaults the scene below (five glowing cubes) gave 27 different images in
300 in-process loads, the most common one 169 times (p_max = 0.56; path integrator: 23 images,
p_max = 0.44; measured with this file's ``_render_many`` and ``SCENE_LOAD_KWARGS`` cleared,
N_RENDERS = 300). N renders are all the same by chance with probability
sum_i p_i^N <= p_max^(N-1) = 0.56^59 ~ 1e-15 for N = 60, so the check below misses the old
behaviour with probability far below 1 %; ``test_check_detects_mitsubas_load_order`` shows it
does catch it.
"""

from __future__ import annotations

import hashlib

import pytest

from lenssim.rendering import variant as variant_mod

N_RENDERS = 60
N_CUBES = 5


def _scene(integrator: str = "direct") -> dict:
    objects = [
        {
            "type": "rectangle",
            "center": [0, 0.5, 4.0],
            "size": [8, 12],
            "normal": [0, -1, 0],
            "reflectance": 0.5,
        }
    ]
    for j in range(N_CUBES):  # thin glowing bars, as in scenes/orthographic_vs_perspective.yaml
        objects.append(
            {
                "type": "cube",
                "center": [-0.9 + 0.6 * j, 0.47, 5.0],
                "size": [0.05, 0.05, 8.0],
                "emission": [3, 3, 0.5],
            }
        )
    return {
        "name": "determinism",
        "render": {"spp": 2, "seed": 0, "integrator": integrator},
        "camera": {
            "model": "orthographic",
            "sensor": {"width_mm": 3.2, "resolution": [32, 24]},
            "view_width_m": 6.0,
            "pose": {"position": [1.5, -1.5, -1.0], "look_at": [0, 0.3, 4.0], "up": [0, -1, 0]},
        },
        "objects": objects,
        "lights": [{"type": "constant", "radiance": 0.5}],
    }


def _render_many(render_scene, integrator: str = "direct") -> dict[str, int]:
    """SHA-256 of the image -> how many of N_RENDERS loads + renders (in this process) gave it."""
    data = _scene(integrator)
    counts: dict[str, int] = {}
    for _ in range(N_RENDERS):
        key = hashlib.sha256(render_scene(data).image.tobytes()).hexdigest()
        counts[key] = counts.get(key, 0) + 1
    return counts


@pytest.mark.parametrize("integrator", ["direct", "path"])
def test_glowing_meshes_give_one_image_per_seed(variant, render_scene, integrator):
    counts = _render_many(render_scene, integrator)
    print(f"{integrator}: {len(counts)} different image(s) in {N_RENDERS} loads + renders")
    assert len(counts) == 1, (
        f"same scene + seed gave {len(counts)} different images, "
        f"seen {sorted(counts.values(), reverse=True)} times"
    )


def test_check_detects_mitsubas_load_order(variant, render_scene, monkeypatch):
    """The power of the check above: with Mitsuba's default load (merge_meshes on) it sees more
    than one image. If this fails, Mitsuba no longer reorders the meshes (see the module
    docstring): then ``optimize=False`` is no longer needed for reproducibility."""
    monkeypatch.setattr(variant_mod, "SCENE_LOAD_KWARGS", {})
    counts = _render_many(render_scene)
    print(f"Mitsuba's default load: {len(counts)} different images in {N_RENDERS} loads + renders")
    assert len(counts) > 1


def test_shapes_and_emitters_keep_the_dict_order(variant):
    """The mechanism itself: every load lists the shapes (and so their area emitters) in the
    order of the scene dict."""
    from lenssim.rendering.renderer import set_variant

    set_variant(variant)
    import mitsuba as mi

    T = mi.ScalarTransform4f
    names = [f"c{j}" for j in range(N_CUBES)]
    d = {"type": "scene"}
    for j, name in enumerate(names):
        d[name] = {
            "type": "cube",
            "to_world": T().translate([j, 0, 0]).scale(0.1),
            "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 1.0}},
        }
    orders = set()
    for _ in range(30):
        scene = variant_mod.load_dict(d)
        orders.add(tuple(e.get_shape().id() for e in scene.emitters()))
    print("emitter orders seen:", orders)
    assert orders == {tuple(names)}


def test_xml_base_scene_keeps_the_file_order(variant, monkeypatch):
    """An XML ``mitsuba_scene`` hands its shapes to lenssim in file order, every load. With
    Mitsuba's default load the Cornell box's order changed between loads (light and green wall
    swapped; 2 orders in 20 loads) and its five white meshes came back as one merged mesh."""
    import re
    from pathlib import Path

    from lenssim.rendering.renderer import set_variant
    from lenssim.scene import mitsuba_xml
    from lenssim.scene.loader import load_scene

    set_variant(variant)
    scenes = Path(__file__).resolve().parents[2] / "scenes"
    loaded = load_scene(scenes / "cornell_box_xml.yaml")
    file_ids = re.findall(r'<shape[^>]*\sid="([^"]+)"', (scenes / "xml" / "cornell_box.xml").read_text())
    base = {"type": "scene", "integrator": {"type": "path"}}

    def orders():
        seen = set()
        for _ in range(20):
            out = mitsuba_xml.with_base_scene(base, loaded)
            seen.add(tuple(v.id() for k, v in out.items() if k.startswith("xml_shape_")))
        return seen

    seen = orders()
    print("file order:", file_ids, "orders seen:", seen)
    assert seen == {tuple(file_ids)}
    monkeypatch.setattr(variant_mod, "SCENE_LOAD_KWARGS", {})
    assert orders() != {tuple(file_ids)}  # the check can fail: Mitsuba's default load merges
