"""Scene keys of camera model lens_system: errors located at the key or the lens file's line."""

from __future__ import annotations

import re
import textwrap

import pytest

from lenssim.scene.loader import SceneError, load_scene

SCENE = """\
name: lens
camera:
  model: lens_system
  lens:
    surfaces:
      - {{radius_mm: 25.8, thickness_mm: 5.3, material: {glass}, semi_diameter_mm: 12.7, stop: true}}
      - {{radius_mm: 0, semi_diameter_mm: 12.7}}
{extra}  sensor: {{width_mm: 12.0, resolution: [64, 48]}}
objects: []
lights: []
"""


def _write(tmp_path, text: str, name: str = "scene.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _error(path) -> SceneError:
    with pytest.raises(SceneError) as info:
        load_scene(path)
    return info.value


def test_a_valid_lens_scene_loads_and_focuses(tmp_path):
    loaded = load_scene(_write(tmp_path, SCENE.format(glass="N-BK7", extra="")))
    lens = loaded.geometry().lens
    assert lens.sensor_distance_mm == pytest.approx(lens.first_order.bfl_mm)  # focus at infinity


def test_a_misspelt_glass_is_reported_at_its_surface_line(tmp_path):
    err = _error(_write(tmp_path, SCENE.format(glass="N-BK8", extra="")))
    assert err.line == 6
    assert err.key == "camera.lens.surfaces[0].material"
    assert "N-BK7" in err.message  # the nearest names are suggested


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ("  focal_length_mm: 50\n", "camera.focal_length_mm"),
        ("  focus_distance_m: 2\n  sensor_distance_mm: 50\n", "camera.sensor_distance_mm"),
        ("  aperture: {blades: 6}\n", "camera.aperture"),
    ],
)
def test_keys_the_prescription_sets_are_refused(tmp_path, extra, key):
    err = _error(_write(tmp_path, SCENE.format(glass="N-BK7", extra=extra)))
    assert err.key == key


def test_lens_keys_belong_to_model_lens_system(tmp_path):
    text = textwrap.dedent(
        """\
        name: t
        camera:
          model: thin_lens
          focal_length_mm: 50
          f_number: 2
          focus_distance_m: 2
          sensor_distance_mm: 52
        objects: []
        lights: []
        """
    )
    assert _error(_write(tmp_path, text)).key == "camera.sensor_distance_mm"


def test_an_error_in_a_lens_file_is_reported_at_the_files_line(tmp_path):
    lens = tmp_path / "bad.yaml"
    lens.write_text(
        "name: bad\nsource: test\nsurfaces:\n"
        "  - {radius_mm: 25.8, thickness_mm: 5.3, material: N-BK8, semi_diameter_mm: 12.7, stop: true}\n"
        "  - {radius_mm: 0, semi_diameter_mm: 12.7}\n"
    )
    text = SCENE.replace(
        "  lens:\n    surfaces:\n      - {{radius_mm: 25.8, thickness_mm: 5.3, material: {glass}, "
        "semi_diameter_mm: 12.7, stop: true}}\n      - {{radius_mm: 0, semi_diameter_mm: 12.7}}\n",
        "  lens: {{file: bad.yaml}}\n",
    ).format(extra="")
    err = _error(_write(tmp_path, text))
    assert err.file.endswith("bad.yaml")
    assert err.line == 4
    assert err.key.startswith("camera.lens.file")


INLINE = """\
name: t
camera:
  model: lens_system
  lens: {{surfaces: [{s0}, {s1}]}}
  sensor: {{width_mm: 36.0, resolution: [32, 24]}}
{extra}objects: []
lights: []
"""


def _inline(tmp_path, s0, s1="{radius_mm: -50, semi_diameter_mm: 10}", extra="  focus_distance_m: 2.0\n"):
    return _error(_write(tmp_path, INLINE.format(s0=s0, s1=s1, extra=extra)))


def test_an_afocal_lens_is_refused_as_having_no_power(tmp_path):
    """Two flat surfaces: the ray from infinity leaves parallel (was a ZeroDivisionError)."""
    err = _inline(
        tmp_path,
        "{radius_mm: 0, thickness_mm: 5, semi_diameter_mm: 10, material: N-BK7, stop: true}",
        "{radius_mm: 0, semi_diameter_mm: 10}",
    )
    assert (err.line, err.key) == (4, "camera.lens")
    assert "no optical power (infinite focal length" in err.message and "expected" in err.message


def test_a_surface_wider_than_its_sphere_is_refused_at_its_semi_diameter(tmp_path):
    err = _inline(
        tmp_path, "{radius_mm: 5, thickness_mm: 5, semi_diameter_mm: 10, material: N-BK7, stop: true}"
    )
    assert (err.line, err.key) == (4, "camera.lens.surfaces[0].semi_diameter_mm")
    assert "sphere of radius 5 mm reaches only 5 mm" in err.message
    assert "expected semi_diameter_mm <= 5" in err.message


def test_a_conic_wider_than_its_square_root_allows_is_refused(tmp_path):
    # 1 − (1 + k)c²h² < 0 at h = 8 for R = 10, k = 1 (an oblate ellipsoid: h ≤ 10/√2).
    err = _inline(
        tmp_path, "{radius_mm: 10, conic: 1, thickness_mm: 5, semi_diameter_mm: 8, material: N-BK7}"
    )
    assert err.key == "camera.lens.surfaces[0].semi_diameter_mm" and "7.07107" in err.message


def test_a_zmx_surface_wider_than_its_sphere_is_refused_at_its_diam_line(tmp_path):
    from pathlib import Path

    from lenssim.lenses import __file__ as lenses_init

    text = (Path(lenses_init).parent / "double_gauss_50mm.zmx").read_text().splitlines()
    first = next(i for i, t in enumerate(text) if t.startswith("SURF 1"))
    curv = next(i for i in range(first, len(text)) if text[i].strip().startswith("CURV"))
    diam = next(i for i in range(first, len(text)) if text[i].strip().startswith("DIAM"))
    text[curv] = '  CURV 2.0E-01 0 0 0 0 ""'  # R = 5 mm, with its semi-diameter of several mm more
    zmx = tmp_path / "rsmall.zmx"
    zmx.write_text("\n".join(text) + "\n")
    extra = f"  lens: {{file: {zmx}}}\n  focus_distance_m: 2.0\n"
    scene = (
        SCENE.split("  lens:")[0]
        + extra
        + "  sensor: {width_mm: 36.0, resolution: [32, 24]}\nobjects: []\nlights: []\n"
    )
    err = _error(_write(tmp_path, scene))
    assert (err.file, err.line) == (str(zmx), diam + 1)
    assert err.key == "camera.lens.file.surfaces[0].semi_diameter_mm"
    assert "sphere of radius 5 mm" in err.message


DOUBLE_GAUSS = """\
name: t
camera:
  model: lens_system
  lens: {{file: double_gauss_50mm}}
  sensor: {{width_mm: 36.0, resolution: [32, 24]}}
  f_number: {n}
objects: []
lights: []
"""


@pytest.mark.parametrize(
    ("n", "words"),
    [
        ("1e-9", ["wider than the lens's largest clear aperture (12.6 mm)", "expected f_number >= 1.37"]),
        ("0.3", ["wider than the lens's largest clear aperture", "expected f_number >= 1.37"]),
        ("1e9", ["smaller than two cells", "the image is black", "expected f_number <= 57.3"]),
        ("100", ["smaller than two cells", "expected f_number <= 57.3"]),
    ],
)
def test_an_f_number_the_lens_cannot_pass_or_the_renderer_cannot_find_is_refused(tmp_path, n, words):
    err = _error(_write(tmp_path, DOUBLE_GAUSS.format(n=n)))
    assert (err.line, err.key) == (6, "camera.f_number")
    assert all(w in err.message for w in words), err.message


@pytest.mark.parametrize("n", ["1.4", "2", "16", "50"])
def test_f_numbers_inside_the_bounds_are_accepted(tmp_path, n):
    load_scene(_write(tmp_path, DOUBLE_GAUSS.format(n=n)))


# --- hostile-test finding (round 3, #7): a lens whose on-axis beam does not get through ---------
# `PARM 2 1.0E+30` on the Double Gauss's first surface rendered an image of mean 0.0 with exit
# status 0 (the paraxial trace, which gives the EFL and pupils, sees only curvatures). The lens
# set-up now traces a 33 × 33 grid of real rays over the entrance pupil (lens_trace.axial_beam)
# and refuses a lens whose real beam carries less than AXIAL_BEAM_MIN_RELATIVE (0.1) of the
# paraxial one, naming the surface at its line.
def _asphere_double_gauss(tmp_path, a4: str):
    from lenssim.optics.lens_files import shipped_lenses

    text = shipped_lenses()["double_gauss_50mm"].read_text()
    head, sep, tail = text.partition("SURF 1\n")
    tail = tail.replace("  TYPE STANDARD\n", f"  TYPE EVENASPH\n  PARM 2 {a4}\n", 1)
    path = tmp_path / "asph.zmx"
    path.write_text(head + sep + tail)
    return path, head.count("\n") + 1  # the SURF 1 line


@pytest.mark.parametrize(("a4", "n"), [("1.0E+30", "2"), ("1.0E+30", "16"), ("1.0E-2", "2")])
def test_a_lens_whose_axial_beam_is_lost_is_refused_at_the_surface_line(tmp_path, a4, n):
    lens, line = _asphere_double_gauss(tmp_path, a4)
    err = _error(_write(tmp_path, DOUBLE_GAUSS.format(n=n).replace("double_gauss_50mm", str(lens))))
    print(err)
    assert (err.file, err.line, err.key) == (str(lens), line, "camera.lens.file.surfaces[0]")
    assert "the on-axis beam does not get through the lens" in err.message
    a4_shown = re.escape(f"{float(a4):g}")
    m = re.search(
        rf"surfaces\[0\] turns them away \(A4 = {a4_shown}: without them (\d+) rays pass", err.message
    )
    passing = int(re.search(r"(\d+) of 861 real rays", err.message)[1])
    assert m and passing < 0.1 * int(m[1]), err.message  # the asphere, removed, restores the beam
    assert "the image would be black or nearly so" in err.message


def test_a_mild_asphere_stopped_down_passes_its_beam(tmp_path):
    """A4 = 0.01 mm⁻³ loses the beam's outer zones at f/2 (above) but not at f/16: the check
    follows the rays, not the coefficient."""
    lens, _ = _asphere_double_gauss(tmp_path, "1.0E-2")
    load_scene(_write(tmp_path, DOUBLE_GAUSS.format(n="16").replace("double_gauss_50mm", str(lens))))


def test_an_inline_surface_that_loses_the_beam_is_refused_at_its_key(tmp_path):
    text = SCENE.format(glass="N-BK7", extra="").replace("stop: true}", "stop: true, aspheric: [1.0e+20]}")
    err = _error(_write(tmp_path, text))
    print(err)
    assert (err.line, err.key) == (6, "camera.lens.surfaces[0]")
    assert "the on-axis beam does not get through the lens" in err.message


def test_shipped_lenses_pass_their_axial_beam_at_every_aperture_and_focus():
    """Real lenses lose part of a paraxially-scaled beam wider than their design to their element
    apertures (which the paraxial fraction counts) and a little to pupil aberration: their real
    beam is 0.85 to 1.07 of the paraxial one here, far above the 0.1 that is refused."""
    from lenssim.optics.lens_files import read_lens_file, shipped_lenses
    from lenssim.optics.lens_trace import axial_beam, lens_camera
    from lenssim.scene.checks import AXIAL_BEAM_MIN_RELATIVE

    worst = []
    for name, path in shipped_lenses().items():
        lens = read_lens_file(path)
        for n in (None, 1.0, 2.0, 8.0, 32.0):
            for focus_m in (None, 0.3):
                beam = axial_beam(lens_camera(lens, f_number=n, focus_distance_m=focus_m))
                worst.append((beam.relative, name, n, focus_m))
    print("least real/paraxial axial beam:", min(worst))
    assert min(worst)[0] > 5 * AXIAL_BEAM_MIN_RELATIVE
