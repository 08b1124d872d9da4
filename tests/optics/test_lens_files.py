"""Lens prescriptions, glasses and lens files (docs/physics.md, "Real lens systems").

Oracles: Schott's catalogue values for N-BK7; the ``opticalglass`` package's own Buchdahl model
glass; rayoptics' reading of the same files (lenssim/validation/oracles/rayoptics_oracle.py); the thick-lens
lensmaker's equation and Snell's law by hand for a singlet.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lenssim.optics.glass import FRAUNHOFER_NM, ModelGlass, abbe_number, catalog_glass, material
from lenssim.optics.lens_files import LENS_DIR, shipped_lenses
from lenssim.optics.prescription import LensError, LensPrescription, Surface, load_lens

sys.path.insert(0, str(Path(__file__).parent))

DATA = Path(__file__).resolve().parents[1] / "data"
EXTERNAL_ZMX = DATA / "US00583336-2-scaled.zmx"

# Schott optical glass data sheet, N-BK7 (517642.251): n_d = 1.51680, V_d = 64.17, n_F = 1.52238,
# n_C = 1.51432. The brief's tolerances: 1e-4 on n_d, 0.05 on V_d (the catalogue's own rounding of
# the Sellmeier fit is 1e-5 on n and 0.01 on V).
SCHOTT_N_BK7 = {"n_d": 1.51680, "v_d": 64.17, "n_F": 1.52238, "n_C": 1.51432}
INDEX_TOL = 1e-4
ABBE_TOL = 0.05
# Two implementations of the same formulas in double precision (first-order data of one model,
# rayoptics vs rayoptics-from-lenssim's-reading; lenssim's Buchdahl vs opticalglass's).
SAME_MODEL_RTOL = 1e-9
# rayoptics puts an object at infinity at 1e10 mm: its pupil and f-number quantities carry about
# 1e-7 relative noise from that (measured: 5e-8 on the entrance pupil of tests/data's file).
PUPIL_RTOL = 1e-6

# Each shipped lens: its nominal focal length (the published design's, after its stated scaling)
# and the tolerance on rayoptics' EFL for it. 1 %: the published values are rounded to 3–4 digits and
# the Double Gauss's glasses are catalogue substitutes for the patent's n_d to ±0.003.
NOMINAL_EFL_MM = {
    "double_gauss_50mm": 50.0,
    "cooke_triplet_50mm": 50.0,
    "wide_angle_22mm": 22.0,
    "telephoto_250mm": 250.0,
    "plano_convex_50mm": 50.0,
    "achromat_100mm": 100.0,
}
EFL_REL_TOL = 0.01


def _oracle():
    pytest.importorskip("rayoptics")
    from lenssim.validation.oracles import load_rayoptics

    return load_rayoptics()


# ---- glasses ---------------------------------------------------------------------------------


def test_n_bk7_index_matches_schotts_catalogue():
    g = material("N-BK7")
    n = {k: float(g.index(FRAUNHOFER_NM[k])) for k in ("d", "F", "C")}
    v = abbe_number(g)
    print(f"N-BK7: n_d={n['d']:.6f} n_F={n['F']:.6f} n_C={n['C']:.6f} V_d={v:.3f}")
    assert (g.name, g.catalog) == ("N-BK7", "Schott")
    assert abs(n["d"] - SCHOTT_N_BK7["n_d"]) < INDEX_TOL
    assert abs(n["F"] - SCHOTT_N_BK7["n_F"]) < INDEX_TOL
    assert abs(n["C"] - SCHOTT_N_BK7["n_C"]) < INDEX_TOL
    assert abs(v - SCHOTT_N_BK7["v_d"]) < ABBE_TOL


def test_catalogue_glass_by_mapping_and_in_other_catalogues():
    assert material({"catalog": "schott", "glass": "n-sf5"}).name == "N-SF5"
    ohara = material("S-BSL7")  # Ohara's N-BK7 equivalent
    assert ohara.catalog == "Ohara"
    assert abs(float(ohara.index(FRAUNHOFER_NM["d"])) - 1.51633) < INDEX_TOL
    with pytest.raises(LensError, match="unknown glass catalogue"):
        material({"catalog": "Acme", "glass": "N-BK7"})


def test_misspelt_glass_suggests_the_nearest_names():
    with pytest.raises(LensError) as err:
        material("N-BK8")
    print(err.value)
    assert "N-BK7" in err.value.message and "did you mean" in err.value.message
    with pytest.raises(LensError) as err:
        first = {"radius_mm": 50, "thickness_mm": 4, "material": "N-SF55", "semi_diameter_mm": 5}
        load_lens({"surfaces": [first, {"radius_mm": 0, "semi_diameter_mm": 5}]})
    assert err.value.key == "surfaces[0].material"
    assert "N-SF5" in err.value.message


def test_model_glass_has_n_d_and_v_d_exactly_and_follows_a_real_glass():
    """Buchdahl's quadratic model through n_d, V_d (lenssim.optics.glass.ModelGlass): n(d) = n_d and
    (n_d − 1)/(n_F − n_C) = V_d to rounding. (opticalglass 1.1.1's own ModelGlass solves the same two
    conditions with the opposite sign in a denominator: for (1.5168, 64.17) its V_d is 68.04, which
    is why lenssim does not use it.) Against the real N-BK7 the model is within 1e-3 from 400 to
    700 nm (a normal glass's partial dispersion)."""
    for n_d, v_d in ((1.5168, 64.17), (1.62, 36.4), (1.85, 23.8)):
        g = ModelGlass(n_d, v_d)
        assert abs(float(g.index(FRAUNHOFER_NM["d"])) - n_d) < 1e-12
        assert abs(abbe_number(g) - v_d) < 1e-9 * v_d
    wl = np.linspace(400.0, 700.0, 13)
    model, real = ModelGlass(1.5168, 64.17), catalog_glass("N-BK7")
    err = np.abs(model.index(wl) - real.index(wl)).max()
    print(f"model glass (1.5168, 64.17) vs Schott N-BK7, 400-700 nm: max |dn| = {err:.2e}")
    assert err < 1e-3


def test_plain_numbers_and_air():
    assert material(None) is None and material("air") is None and material(1) is None
    assert material(1.7).index(450.0) == 1.7
    assert material("1.6").index(650.0) == 1.6
    code = material("517642")  # six-digit glass code: n_d 1.517, V_d 64.2
    assert float(code.index(FRAUNHOFER_NM["d"])) == pytest.approx(1.517) and abbe_number(
        code
    ) == pytest.approx(64.2)
    for bad in (0.9, 517642, float("nan"), True, {"n_d": 1.5}, {"n_d": 1.5, "v_d": -3}):
        with pytest.raises(LensError):
            material(bad)


def test_catalogue_loading_is_lazy_and_cached():
    """Importing the lens modules loads no catalogue; the first lookup loads one; repeats are free."""
    import subprocess

    code = (
        "import sys, time; import lenssim.optics.lens_files, lenssim.optics.glass as g; "
        "print('opticalglass' in sys.modules); t = time.perf_counter(); g.material('N-BK7'); "
        "t1 = time.perf_counter() - t; t = time.perf_counter(); g.material('N-SF5'); "
        "print(t1, time.perf_counter() - t)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    loaded, first, second = out.stdout.split()
    print(f"first Schott lookup {float(first):.2f} s (import + catalogue), next {float(second) * 1e3:.1f} ms")
    assert loaded == "False"
    assert float(second) < 0.1 * float(first)


# ---- prescriptions --------------------------------------------------------------------------


def test_prescription_indices_stop_and_scaled_stop():
    lens = load_lens("plano_convex_50mm")
    wl = np.array([486.1327, 587.5618, 656.2725])
    n = lens.indices(wl)
    assert n.shape == (2, 3) and np.all(n[1] == 1.0) and n[0, 0] > n[0, 1] > n[0, 2]
    assert lens.stop_index() == 0
    assert lens.scaled_stop(3.0).surfaces[0].semi_diameter_mm == 3.0
    assert lens.scaled_stop(3.0).surfaces[1] == lens.surfaces[1]
    with pytest.raises(LensError):
        lens.scaled_stop(0.0)
    with pytest.raises(LensError, match="more than one stop"):
        LensPrescription(
            surfaces=(Surface(10, 1, 2, stop=True), Surface(0, 0, 2, stop=True)), name="x", source="x"
        )


def test_inline_surfaces_and_their_errors():
    rows = [
        {
            "radius_mm": 56.2,
            "thickness_mm": 8.75,
            "material": {"n_d": 1.62, "v_d": 60.3},
            "semi_diameter_mm": 28,
        },
        {"radius_mm": 0, "thickness_mm": 5, "stop": True, "semi_diameter_mm": 15},
        {"radius_mm": -79.41, "semi_diameter_mm": 20, "conic": -0.5, "aspheric": [1.2e-6, -3e-9]},
    ]
    lens = load_lens({"surfaces": rows})
    assert lens.stop_index() == 1 and lens.surfaces[2].aspheric == (1.2e-6, -3e-9)
    assert lens.surfaces[2].thickness_mm == 0.0
    cases = [
        ({k: v for k, v in rows[0].items() if k != "thickness_mm"}, "surfaces[0].thickness_mm"),
        ({**rows[0], "thickness_mm": None}, "surfaces[0].thickness_mm"),
        ({**rows[0], "semi_diameter_mm": -1}, "surfaces[0].semi_diameter_mm"),
        ({**rows[0], "radius": 3}, "surfaces[0]"),
        ({**rows[0], "aspheric": "big"}, "surfaces[0].aspheric"),
    ]
    for bad, key in cases:
        with pytest.raises(LensError) as err:
            load_lens({"surfaces": [bad, *rows[1:]]})
        print(err.value)
        assert err.value.key == key, err.value
    with pytest.raises(LensError) as err:
        load_lens({"surfaces": [*rows[:2], {**rows[2], "material": "N-BK7"}]})
    assert "last surface must be air" in err.value.message
    with pytest.raises(LensError) as err:
        load_lens({"surfaces": [*rows[:2], {**rows[2], "thickness_mm": 40.0}]})
    assert err.value.key == "surfaces[2].thickness_mm" and "sensor_distance_mm" in err.value.message


# ---- lens files ------------------------------------------------------------------------------


def test_every_shipped_lens_loads_with_its_source_and_focal_length():
    ro = _oracle()
    shipped = shipped_lenses()
    assert set(shipped) == set(NOMINAL_EFL_MM)
    assert {p.suffix for p in shipped.values()} == {".zmx", ".dat", ".yaml"}
    for name, path in shipped.items():
        lens = load_lens(name)
        assert lens == load_lens({"file": str(path)})
        assert 0 <= lens.stop_index() < len(lens.surfaces)
        assert any(w in lens.source for w in ("patent", "Design", "data sheet", "Modern Lens Design")), (
            name,
            lens.source,
        )
        fo = ro.build_model(lens).first_order()
        print(f"{name:20s} EFL {fo.efl_mm:8.3f} mm  f/{fo.fno:.2f}  BFL {fo.bfl_mm:7.3f} mm")
        assert abs(fo.efl_mm - NOMINAL_EFL_MM[name]) < EFL_REL_TOL * NOMINAL_EFL_MM[name]
    # the .dat lenses' source lines are in their comments
    assert "Modern Lens Design" in load_lens("telephoto_250mm").source


def test_lens_paths_resolve_relative_to_the_scene_then_shipped_names(tmp_path):
    (tmp_path / "lenses").mkdir()
    own = tmp_path / "lenses" / "mine.dat"
    own.write_text("# a test lens\n50 5 1.5 20\n-50 0 0 20\n0 0 0 10\n")
    assert load_lens({"file": "lenses/mine.dat"}, tmp_path).path == str(own)
    assert load_lens("double_gauss_50mm", tmp_path).name.startswith("Double Gauss")
    assert load_lens("double_gauss_50mm.zmx", tmp_path).path == str(LENS_DIR / "double_gauss_50mm.zmx")
    with pytest.raises(LensError) as err:
        load_lens({"file": "lenses/nope.zmx"}, tmp_path)
    assert err.value.key == "file" and "double_gauss_50mm" in err.value.message


def test_pbrt_dat_conventions(tmp_path):
    """pbrt-v4 RealisticCamera: n = 0 is air, the fourth column a diameter, radius 0 the stop."""
    lens = load_lens("wide_angle_22mm")
    assert lens.surfaces[0].semi_diameter_mm == pytest.approx(23.716 / 2)
    assert lens.stop_index() == 5 and lens.surfaces[5].material is None
    assert lens.surfaces[1].material is None  # n = 1
    assert lens.surfaces[0].material.index(500.0) == 1.54


def test_utf16_zmx_reads_like_utf8(tmp_path):
    text = (LENS_DIR / "double_gauss_50mm.zmx").read_text()
    ref = load_lens("double_gauss_50mm")
    for enc in ("utf-16", "utf-16-be", "utf-8-sig"):
        p = tmp_path / f"dg_{enc}.zmx"
        data = text.encode(enc)
        if enc == "utf-16-be":
            data = b"\xfe\xff" + data
        p.write_bytes(data)
        got = load_lens(p)
        assert got.surfaces == ref.surfaces and got.name == ref.name, enc


ASPH_ZMX = """VERS 190513 80 123457
MODE SEQ
NAME asphere test
UNIT MM X W X CM MR CPMM
ENPD 1.0E+1
YFLN 0 5 0 0 0 0 0 0 0 0 0 0
WAVM 1 5.875618E-1 1
PWAV 1
SURF 0
  TYPE STANDARD
  DISZ INFINITY
SURF 1
  STOP
  TYPE EVENASPH
  CURV 5.0E-2 0 0 0 0 ""
  PARM 1 0
  PARM 2 1.0E-5
  PARM 3 -2.0E-8
  PARM 4 3.0E-11
  DISZ 4
  GLAS N-BK7 0 0 1.5 4.0E+1 0 0 0 0 0 0
  CONI -1.2
  DIAM 6 1 0 0 1 ""
SURF 2
  TYPE STANDARD
  CURV -1.0E-2 0 0 0 0 ""
  DISZ 30
  DIAM 6 1 0 0 1 ""
SURF 3
  TYPE STANDARD
  DISZ 0
  DIAM 1 0 0 0 1 ""
"""


def test_zmx_even_asphere_parm_convention_matches_rayoptics(tmp_path):
    """Zemax EVENASPH: PARM 1 is the r² term, PARM 2 A4 (r⁴), PARM 3 A6, ... (rayoptics zmxread
    maps PARM i to its coefficient of r^(2i)); the sag agrees with rayoptics' EvenPolynomial."""
    ro = _oracle()
    p = tmp_path / "asph.zmx"
    p.write_text(ASPH_ZMX)
    lens = load_lens(p)
    s = lens.surfaces[0]
    assert s.aspheric == (1e-5, -2e-8, 3e-11) and s.conic == -1.2 and s.radius_mm == 20.0
    assert lens.image_distance_mm == 30.0
    theirs = ro.open_file_model(p)
    profile = theirs.seq_model.ifcs[1].profile
    r = np.linspace(0.0, 6.0, 7)
    ours = s.sag_mm(r)
    ref = np.array([profile.sag(0.0, y) for y in r])
    print("max sag difference (mm):", np.abs(ours - ref).max())
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-12)


def _broken(tmp_path, name, text, encoding="utf-8"):
    p = tmp_path / name
    p.write_bytes(text.encode(encoding))
    with pytest.raises(LensError) as err:
        load_lens(p)
    print(err.value)
    assert err.value.path == str(p)
    return err.value


def _line_of(text, needle):
    return next(i for i, line in enumerate(text.splitlines(), start=1) if needle in line)


def test_broken_files_report_their_line(tmp_path):
    bad_curv = ASPH_ZMX.replace("CURV -1.0E-2", "CURV -1.0E-2x")
    assert _broken(tmp_path, "a.zmx", bad_curv).line == _line_of(bad_curv, "CURV -1.0E-2x")
    bad_glass = ASPH_ZMX.replace("GLAS N-BK7", "GLAS N-BK77")
    err = _broken(tmp_path, "b.zmx", bad_glass, "utf-16")
    assert err.line == _line_of(bad_glass, "GLAS N-BK77") and err.key == "surfaces[0].material"
    assert "N-BK7" in err.message
    mirror = ASPH_ZMX.replace("GLAS N-BK7", "GLAS MIRROR")
    assert _broken(tmp_path, "c.zmx", mirror).line == _line_of(mirror, "GLAS MIRROR")
    coord = ASPH_ZMX.replace("TYPE EVENASPH", "TYPE COORDBRK")
    assert _broken(tmp_path, "d.zmx", coord).line == _line_of(coord, "TYPE COORDBRK")
    pick = ASPH_ZMX.replace('  DIAM 6 1 0 0 1 ""\nSURF 2', '  DIAM 6 2 2 0 1 ""\nSURF 2')
    assert _broken(tmp_path, "e.zmx", pick).line == _line_of(pick, "DIAM 6 2 2")
    no_diam = ASPH_ZMX.replace('  DIAM 6 1 0 0 1 ""\nSURF 2', "SURF 2")
    assert _broken(tmp_path, "f.zmx", no_diam).key == "surfaces[0].semi_diameter_mm"

    dat = "# lens\n50 5 1.5 20\n-50 5 1\n0 0 0 10\n"
    assert _broken(tmp_path, "g.dat", dat).line == 3
    dat = "# lens\n50 5 1.5 20\n-50 5 1 abc\n"
    assert _broken(tmp_path, "h.dat", dat).line == 3
    dat = "# lens\n50 5 1.5 20\n-50 -5 1 20\n0 0 0 10\n"
    err = _broken(tmp_path, "i.dat", dat)
    assert err.line == 3 and err.key == "surfaces[1].thickness_mm"

    yml = (LENS_DIR / "cooke_triplet_50mm.yaml").read_text().replace("material: N-SF5", "material: N-SF55")
    err = _broken(tmp_path, "j.yaml", yml)
    assert err.line == _line_of(yml, "N-SF55") and err.key == "surfaces[2].material"
    yml = "name: x\nsource: y\nsurfaces:\n  - {radius_mm: 10, thickness_mm: 1, semi_diameter_mm: 2}\n"
    yml += "  - [1, 2]\n"
    assert _broken(tmp_path, "k.yaml", yml).line == 5
    assert _broken(tmp_path, "l.yaml", "name: x\nsurfaces: [\n").line is not None


def test_external_zmx_reads_like_rayoptics_reads_it():
    """A Zemax file from outside lenssim (tests/data/README.md): lenssim's reading, rebuilt in
    rayoptics, has the first-order data of rayoptics' own reading; its DIAM pickups are resolved
    (rayoptics 0.9.8 leaves them at 1 mm)."""
    ro = _oracle()
    lens = load_lens(EXTERNAL_ZMX)
    sd = [s.semi_diameter_mm for s in lens.surfaces]
    # the rear half picks up the front half's apertures (surfaces 8-12 from 6, 5, 4, 3, 2)
    assert sd[7:12] == [sd[5], sd[4], sd[3], sd[2], sd[1]]
    assert [s.radius_mm for s in lens.surfaces[7:12]] == pytest.approx(
        [-s.radius_mm for s in lens.surfaces[5:0:-1]]
    )
    ours = ro.build_model(lens, image_distance_mm=lens.image_distance_mm).first_order()
    theirs = ro.open_file_model(EXTERNAL_ZMX).first_order()
    print("lenssim→rayoptics:", ours)
    print("rayoptics' reading:", theirs)
    for key in ("efl_mm", "bfl_mm", "ffl_mm"):
        assert getattr(ours, key) == pytest.approx(getattr(theirs, key), rel=SAME_MODEL_RTOL), key
    for key in ("enp_dist_mm", "exp_dist_mm"):
        assert getattr(ours, key) == pytest.approx(getattr(theirs, key), rel=PUPIL_RTOL), key
    # pupil magnification does not depend on how the pupil is specified
    assert ours.exp_diameter_mm / ours.enp_diameter_mm == pytest.approx(
        theirs.exp_diameter_mm / theirs.enp_diameter_mm, rel=PUPIL_RTOL
    )


# ---- the oracle itself -----------------------------------------------------------------------

# A thick biconvex singlet of constant index (no dispersion): R1 = 50, R2 = −40, t = 6, n = 1.5.
SINGLET = dict(r1=50.0, r2=-40.0, t=6.0, n=1.5, sd=10.0)


def _singlet():
    s = SINGLET
    return LensPrescription(
        surfaces=(
            Surface(s["r1"], s["t"], s["sd"], material(s["n"]), stop=True),
            Surface(s["r2"], 0.0, s["sd"]),
        ),
        name="singlet",
        source="test",
    )


def test_oracle_first_order_of_a_singlet_is_the_lensmakers_equation():
    """Thick lens in air (Hecht, Optics, §6.2.1): 1/f = (n − 1)[1/R1 − 1/R2 + (n − 1) t/(n R1 R2)],
    BFL = f (1 − (n − 1) t/(n R1)), FFL = −f (1 + (n − 1) t/(n R2)); stop at the first vertex:
    entrance pupil there, of the stop's diameter."""
    ro = _oracle()
    s = SINGLET
    n, r1, r2, t = s["n"], s["r1"], s["r2"], s["t"]
    f = 1.0 / ((n - 1) * (1 / r1 - 1 / r2 + (n - 1) * t / (n * r1 * r2)))
    bfl = f * (1 - (n - 1) * t / (n * r1))
    ffl = -f * (1 + (n - 1) * t / (n * r2))
    fo = ro.build_model(_singlet()).first_order()
    print(f"lensmaker f={f:.9f} BFL={bfl:.9f}; rayoptics f={fo.efl_mm:.9f} BFL={fo.bfl_mm:.9f}")
    assert fo.efl_mm == pytest.approx(f, rel=SAME_MODEL_RTOL)
    assert fo.bfl_mm == pytest.approx(bfl, rel=SAME_MODEL_RTOL)
    assert fo.ffl_mm == pytest.approx(ffl, rel=SAME_MODEL_RTOL)
    assert fo.enp_dist_mm == pytest.approx(0.0, abs=1e-12)
    assert fo.enp_diameter_mm == pytest.approx(2 * s["sd"], rel=PUPIL_RTOL)
    assert fo.fno == pytest.approx(f / (2 * s["sd"]), rel=PUPIL_RTOL)


def _refract(d, normal, mu):
    """Vector Snell (docs/physics.md, "Real lens systems"): normal facing the incoming ray, mu = n1/n2."""
    cos_i = -normal @ d
    k = 1 - mu**2 * (1 - cos_i**2)
    return mu * d + (mu * cos_i - np.sqrt(k)) * normal


def _sphere_hit(p, d, z_vertex, radius):
    centre = np.array([0.0, 0.0, z_vertex + radius])
    oc = p - centre
    b = oc @ d
    disc = b * b - (oc @ oc - radius**2)
    t = -b - np.sign(radius) * np.sqrt(disc)  # the nearer cap: the one through the vertex
    hit = p + t * d
    normal = (hit - centre) / radius  # points toward +z at the vertex for either sign... facing -d
    if normal @ d > 0:
        normal = -normal
    return hit, normal


def test_oracle_real_ray_trace_of_a_singlet_matches_snell_by_hand():
    """A skew ray through the singlet, traced here with the sphere intersection and vector Snell,
    and by rayoptics: every intersection point within 1e-9 mm."""
    ro = _oracle()
    s = SINGLET
    oracle = ro.build_model(_singlet())
    p0 = np.array([3.0, -2.0, -20.0])
    d0 = np.array([-0.05, 0.08, 1.0])
    d0 = d0 / np.linalg.norm(d0)
    got = oracle.trace_real_ray(p0, d0)
    h1, n1 = _sphere_hit(p0, d0, 0.0, s["r1"])
    d1 = _refract(d0, n1, 1.0 / s["n"])
    h2, n2 = _sphere_hit(h1, d1, s["t"], s["r2"])
    d2 = _refract(d1, n2, s["n"])
    err = np.abs(got["points_mm"] - np.array([h1, h2])).max()
    print(f"rayoptics vs hand trace: max point error {err:.2e} mm")
    assert err < 1e-9
    np.testing.assert_allclose(got["directions"][-1], d2, atol=1e-12)
    # a ray that starts at the first vertex plane works too
    assert oracle.trace_real_ray([0.0, 1.0, 0.0], [0, 0, 1])["points_mm"][0][2] == pytest.approx(
        (s["r1"] - np.sqrt(s["r1"] ** 2 - 1.0)), abs=1e-12
    )


def test_oracle_traces_shipped_lens_and_reports_seidel_spherical():
    ro = _oracle()
    oracle = ro.build_model(load_lens("double_gauss_50mm"))
    ray = oracle.trace_real_ray([0.0, 5.0, -10.0], [0.0, 0.0, 1.0])
    assert ray["points_mm"].shape == (11, 3)
    assert np.all(np.diff(ray["points_mm"][:, 2][[0, 1, 2]]) > 0)
    t0 = time.perf_counter()
    seidel = oracle.seidel()
    print(f"Seidel sums in {time.perf_counter() - t0:.2f} s:\n{seidel.loc['sum']}")
    assert np.isfinite(seidel.loc["sum", "S-I"])


def test_oracle_chief_ray_distortion_agrees_with_its_own_aimed_real_ray():
    """The oracle's chief-ray distortion (rayoptics aims the ray at the stop centre) against a ray
    aimed here with the oracle's single-ray trace (secant search on the start height until the ray
    crosses the stop surface on the axis): image heights within 1e-6 mm; the Nakamura wide-angle
    shows barrel distortion (negative), as a retrofocus wide-angle does."""
    ro = _oracle()
    lens = load_lens("wide_angle_22mm")
    oracle = ro.build_model(lens)
    stop = lens.stop_index()
    theta = np.radians(30.0)
    d = np.array([0.0, np.sin(theta), np.cos(theta)])

    def stop_height(y0):
        return oracle.trace_real_ray([0.0, y0, -5.0], d)["points_mm"][stop][1]

    y_a, y_b = -8.0, -4.0
    for _ in range(30):
        h_a, h_b = stop_height(y_a), stop_height(y_b)
        if abs(h_b) < 1e-12:
            break
        y_a, y_b = y_b, y_b - h_b * (y_b - y_a) / (h_b - h_a)
    mine = oracle.trace_real_ray([0.0, y_b, -5.0], d)["image_point_mm"][1]
    theirs = oracle.chief_ray_image_height_mm(30.0)
    dist = oracle.distortion_percent(30.0)
    print(f"30 deg chief ray: aimed here {mine:.9f} mm, rayoptics {theirs:.9f} mm; distortion {dist:.3f} %")
    assert abs(mine - theirs) < 1e-6
    assert dist < 0.0


def test_double_gauss_glasses_stand_in_for_the_patents_indices():
    """The shipped Double Gauss keeps the published n_d of each element (Smith, Modern Lens Design,
    p. 312, as transcribed: 1.670, 1.670, 1.699, 1.603, 1.658, 1.717) to within 0.0031, the largest
    gap to the nearest Schott glass of the element's kind (N-LAK10 for 1.717)."""
    lens = load_lens("double_gauss_50mm")
    n = lens.indices(FRAUNHOFER_NM["d"])
    glass = [i for i, s in enumerate(lens.surfaces) if s.material is not None]
    published = [1.670, 1.670, 1.699, 1.603, 1.658, 1.717]
    gaps = np.abs(n[glass] - published)
    print("n_d substitutes minus published:", np.round(n[glass] - published, 5).tolist())
    assert len(glass) == len(published) and gaps.max() < 0.0031


@pytest.mark.parametrize(
    "line",
    ["DIAM 0 2 abc", "DIAM 0 2 inf", "DIAM 0 2 -1", "CURV 0.01 4 abc 1", "CURV 0.01 4 2 nan", "CONI inf"],
)
def test_malformed_zmx_pickups_and_non_finite_numbers_are_lens_errors_at_their_line(tmp_path, line):
    """A pickup's surface number that is not a whole number, or any inf/NaN, is a LensError at
    its line (it escaped as ValueError/OverflowError, an 'internal error', before)."""
    text = (LENS_DIR / "double_gauss_50mm.zmx").read_text().splitlines()
    at = next(i for i, t in enumerate(text) if t.strip().startswith("DIAM"))
    text.insert(at + 1, "  " + line)
    p = tmp_path / "bad.zmx"
    p.write_text("\n".join(text) + "\n")
    with pytest.raises(LensError) as err:
        load_lens(p)
    assert err.value.line == at + 2


# ---- hostile-test finding (round 3, #7): nonsense aspheric terms --------------------------------
# `PARM 99 1.0` on an EVENASPH surface became the coefficient of r^198 and rendered a near-black
# image without a word. Zemax's Even Asphere has PARM 1 … 8 (α₁ … α₈ of r², r⁴, …, r¹⁶; OpticStudio
# manual, Surface Types: Even Asphere); another index with a non-zero value is refused at its line.
@pytest.mark.parametrize("parm", ["PARM 99 1.0", "PARM 9 1.0E-20", "PARM 0 1"])
def test_zmx_parm_index_that_is_no_even_asphere_term_is_refused_at_its_line(tmp_path, parm):
    text = ASPH_ZMX.replace("  PARM 4 3.0E-11\n", f"  PARM 4 3.0E-11\n  {parm}\n")
    err = _broken(tmp_path, "p.zmx", text)
    assert err.line == _line_of(text, parm) and err.key == "surfaces[0].aspheric"
    assert f"PARM {parm.split()[1]} is not a term of an even asphere" in err.message
    assert "PARM 1 to 8" in err.message


def test_zmx_zero_parm_beyond_the_terms_is_harmless_and_ignored(tmp_path):
    p = tmp_path / "z.zmx"
    p.write_text(ASPH_ZMX.replace("  PARM 4 3.0E-11\n", "  PARM 4 3.0E-11\n  PARM 12 0\n"))
    assert load_lens(p).surfaces[0].aspheric == (1e-5, -2e-8, 3e-11)


def test_zmx_parm_1_is_refused_at_its_own_line(tmp_path):
    text = ASPH_ZMX.replace("  PARM 1 0\n", "").replace(
        "  PARM 4 3.0E-11\n", "  PARM 4 3.0E-11\n  PARM 1 0.5\n"
    )
    err = _broken(tmp_path, "q.zmx", text)
    assert err.line == _line_of(text, "PARM 1 0.5") and "PARM 1" in err.message


def test_aspheric_sag_beyond_float32_is_refused_at_the_parm_line(tmp_path):
    """A4 = 1e36 mm⁻³ over a 6 mm semi-diameter: sag 1e36·6⁴ = 1.3e39 mm, slope 4·1e36·6³ = 8.6e38,
    beyond float32's 3.4e38 (the renderer's arithmetic): refused where the terms are written."""
    text = ASPH_ZMX.replace("PARM 2 1.0E-5", "PARM 2 1.0E+36")
    err = _broken(tmp_path, "f.zmx", text)
    assert err.line == _line_of(text, "PARM 1 0") and err.key == "surfaces[0].aspheric"
    assert "beyond 32-bit floats" in err.message and "1.3e+39" in err.message
    with pytest.raises(LensError, match="beyond 32-bit floats"):
        Surface(radius_mm=20.0, thickness_mm=1.0, semi_diameter_mm=6.0, aspheric=(1e36,))
    Surface(
        radius_mm=20.0, thickness_mm=1.0, semi_diameter_mm=6.0, aspheric=(1e30,)
    )  # finite: the beam check's


def test_lens_files_record_the_line_of_each_surface(tmp_path):
    p = tmp_path / "asph.zmx"
    p.write_text(ASPH_ZMX)
    assert load_lens(p).surface_lines == (_line_of(ASPH_ZMX, "SURF 1"), _line_of(ASPH_ZMX, "SURF 2"))
    dat = tmp_path / "l.dat"
    dat.write_text("# a singlet\n50 5 1.5 20\n\n0 40 0 18\n")
    assert load_lens(dat).surface_lines == (2, 4)
