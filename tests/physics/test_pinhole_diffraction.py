"""``camera.diffraction``: the rendered irradiance convolved with the aperture's PSF.

The checks (the Airy ring r = 1.22·λv/d per channel within 2 %, energy within 0.5 %; the
pinhole-size sweep against Rayleigh's 1.9·√(vλ) within 15 % and the closed form 1.72·√(vλ)
within 3 %) are defined once, in ``lenssim/validation/registry/diffraction.py``, and run both here
and by ``lenssim validate``; these tests assert that every record passed and print what was
measured (``pytest -s``).
"""

from __future__ import annotations

import pytest

from lenssim.validation.registry import assert_passed, run_check
from lenssim.validation.registry.diffraction import point_scene


def test_rendered_airy_ring_and_energy(render_scene):
    assert_passed(run_check("diffraction.airy-ring", render_scene))


def test_ideal_pinhole_with_diffraction_is_refused():
    from lenssim.scene.loader import SceneError, scene_from_data

    data = point_scene(True)
    data["camera"]["aperture_diameter_mm"] = 0.0
    with pytest.raises(SceneError, match="no finite diffraction pattern"):
        scene_from_data(data)


def test_pinhole_size_sweep_is_sharpest_near_rayleighs_diameter(render_scene):
    """Rayleigh (Phil. Mag. 31, 1891): the best pinhole is d ≈ 1.9·√(vλ), the most concentrated
    image of a point; with ``diffraction: fresnel`` the closed form gives 1.72·√(vλ). Not every
    sharpness measure agrees: the 10–90 % edge width is smallest near 1.35·√(vλ)
    (tests/optics/test_diffraction.py)."""
    full = run_check("diffraction.pinhole-size", render_scene)
    assert_passed(full)
    # --quick sweeps only the top three sizes: the same parabola, so the same estimate, checked
    # against the same tolerances.
    quick = run_check("diffraction.pinhole-size", render_scene, quick=True)
    assert_passed(quick)
    assert "worst of 3" in quick.records[3].quantity and "worst of 5" in full.records[3].quantity
    assert quick.records[0].measured == full.records[0].measured
    assert [r.tolerance for r in quick.records] == [r.tolerance for r in full.records]
