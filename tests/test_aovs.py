"""``render.aovs: [depth, normal]`` → ``aovs.exr``: depth and normals against the analytic plane,
the image unchanged by the AOV pass, bad values refused in one line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lenssim.cli import main

W, H, SPP = 48, 32, 16
Z0_M = 2.0  # the plane crosses the optical axis here
TILT_DEG = 30.0  # the plane's normal, turned about the camera's y axis
FOCAL_MM, SENSOR_MM = 30.0, 36.0
#: float32 ray–plane intersection: a few ulp of the hit distance (eps32 = 2⁻²³), 16 ulp of Z.
F32_REL = 16 * 2.0**-23
#: Monte Carlo tolerance of a pixel's mean over SPP uniform positions: 5 standard errors
#: (σ_pixel = |dZ/du|/√12 for the box filter's uniform positions); with 1536 pixels the chance
#: that any one exceeds it is about 1e-3.
N_SIGMA = 5.0


def _plane_scene(model="pinhole", tilt_deg=TILT_DEG, aovs=("depth", "normal"), **camera):
    t = math.radians(tilt_deg)
    return {
        "name": "aov_plane",
        "render": {"spp": SPP, "seed": 3, "integrator": "direct", "aovs": list(aovs)},
        "camera": {
            "model": model,
            "sensor": {"width_mm": SENSOR_MM, "resolution": [W, H]},
            "focal_length_mm": FOCAL_MM,
            "pose": {"position": [0, 0, 0], "look_at": [0, 0, 1], "up": [0, -1, 0]},
            **camera,
        },
        "objects": [
            {
                "type": "rectangle",
                "center": [0, 0, Z0_M],
                "size": [10, 10],
                "normal": [math.sin(t), 0.0, -math.cos(t)],
                "reflectance": {"checkerboard": {"squares": [20, 20], "colors": [0.8, 0.1]}},
            }
        ],
        "lights": [{"type": "constant", "radiance": 1.0}],
    }


def _pixel_mean_z(K, tilt_deg):
    """Mean over each pixel of the z of a plane through (0, 0, Z0) with normal (sin φ, 0, −cos φ).

    A pinhole ray through pixel u has direction (x′, y′, 1), x′ = (u − cx)/fx (no skew); the plane
    n·X = n·X0 gives Z(u) = Z0 / (1 − tan φ · x′), independent of v. Over the pixel's width
    (u0 ± ½, the box filter's uniform samples) the mean is (Z0/b)·ln((a + b/2)/(a − b/2)) with
    a = 1 − tan φ (u0 − cx)/fx, b = tan φ / fx. Returns (mean Z, dZ/du at the centre), W wide.
    """
    fx, cx = K[0, 0], K[0, 2]
    tan = math.tan(math.radians(tilt_deg))
    u0 = np.arange(W, dtype=float)
    a, b = 1 - tan * (u0 - cx) / fx, tan / fx
    mean = Z0_M / b * np.log((a + b / 2) / (a - b / 2))
    slope = Z0_M * b / a**2
    return mean, slope


@pytest.fixture(scope="module")
def pinhole(render_scene):
    return render_scene(_plane_scene())


def test_depth_aov_of_a_tilted_plane_is_its_pixel_mean_z(pinhole):
    z = pinhole.aovs["depth.Z_m"].astype(float)
    expect, slope = _pixel_mean_z(pinhole.geometry.K, TILT_DEG)
    tol = N_SIGMA * np.abs(slope) / math.sqrt(12 * SPP) + F32_REL * expect
    err = np.abs(z - expect[None, :])
    print(
        f"\ndepth.Z_m of a plane tilted {TILT_DEG}°: Z from {expect.min():.4f} to {expect.max():.4f} m, "
        f"max |error| {err.max():.2e} m (tolerance ≤ {tol.max():.2e} m), "
        f"max error/tolerance {np.max(err / tol[None, :]):.2f}"
    )
    assert np.all(pinhole.aovs["coverage"] == 1.0)
    assert np.all(err <= tol[None, :])
    # The distance along the ray, Z/cos θ = Z·|(x′, y′, 1)|, would fail this test: it differs from
    # Z by far more than the tolerance over most of the frame.
    K = pinhole.geometry.K
    v, u = np.mgrid[0:H, 0:W].astype(float)
    ray_len = np.sqrt(1 + ((u - K[0, 2]) / K[0, 0]) ** 2 + ((v - K[1, 2]) / K[1, 1]) ** 2)
    assert np.median(np.abs(expect[None, :] * (ray_len - 1)) / tol[None, :]) > 10


def test_normal_aov_is_the_planes_world_normal(pinhole):
    t = math.radians(TILT_DEG)
    n_expect = np.array([math.sin(t), 0.0, -math.cos(t)])
    n = np.stack([pinhole.aovs[f"normal.{c}"] for c in "XYZ"], axis=-1).astype(float)
    err = np.abs(n - n_expect).max()
    print(
        f"\nnormal AOV: expected {n_expect.round(6).tolist()}, "
        f"max |error| {err:.2e} (tolerance {F32_REL:.1e})"
    )
    assert err <= F32_REL


def test_aovs_leave_the_image_bit_identical(render_scene, pinhole):
    plain = render_scene(_plane_scene(aovs=()))
    assert plain.aovs is None
    same = np.array_equal(plain.image, pinhole.image)
    print(
        f"\nimage with AOVs == image without: {same} (max |diff| {np.abs(plain.image - pinhole.image).max()})"
    )
    assert same


def test_thin_lens_depth_is_z_whatever_point_of_the_lens_the_ray_leaves(render_scene):
    """A fronto-parallel plane out of focus (f/2, focused at 1 m): every hit has z = Z0 exactly,
    though the rays leave the aperture from different points (their lengths differ)."""
    res = render_scene(_plane_scene("thin_lens", tilt_deg=0.0, f_number=2.0, focus_distance_m=1.0))
    z = res.aovs["depth.Z_m"].astype(float)
    err = np.abs(z - Z0_M).max()
    print(f"\nthin lens f/2 focused at 1 m, plane at {Z0_M} m: max |depth.Z_m − Z0| = {err:.2e} m")
    assert err <= F32_REL * Z0_M


def test_moving_object_aovs_average_over_the_time_slices(render_scene):
    """A sphere crossing part of the frame: every ray of every slice hits the plane (which fills the
    view) or the sphere, so coverage is exactly 1 (hits and passed sum over the same slices; it is
    not clipped, :func:`lenssim.rendering.aovs.develop`), the static plane away from the sphere's
    path keeps z = Z0, and the path's pixels read nearer."""
    data = _plane_scene(tilt_deg=0.0)
    data["camera"]["exposure_s"] = 0.02
    data["objects"].append(
        {
            "type": "sphere",
            "center": [-0.3, 0.0, 1.0],
            "radius": 0.08,
            "motion": {"velocity_m_s": [30.0, 0, 0]},
        }
    )
    res = render_scene(data)
    z, cov = res.aovs["depth.Z_m"].astype(float), res.aovs["coverage"]
    far_rows = np.r_[0:4, H - 4 : H]  # the sphere (|y| ≤ 0.08 m at 1 m) never reaches these rows
    err = np.abs(z[far_rows] - Z0_M).max()
    print(
        f"\nmoving sphere: {res.time.time_slices} slices, coverage {cov.min()}–{cov.max()}, "
        f"rows off the path |z − Z0| max {err:.2e} m, nearest mean z on the path {z.min():.3f} m"
    )
    assert res.time.time_slices > 1
    assert np.all(cov == 1.0)
    assert err <= F32_REL * Z0_M
    assert z.min() < 0.9 * Z0_M


def test_render_writes_aovs_exr_and_records_it(tmp_path, capsys, variant):
    import yaml

    from lenssim.io.aov_exr import read_aovs_exr
    from lenssim.io.atomic import OUTPUT_FILES
    from lenssim.io.exr import read_exr

    scene = tmp_path / "plane.yaml"
    data = _plane_scene()
    data["render"].update(spp=2, variant=variant)
    scene.write_text(yaml.safe_dump(data))
    assert main(["render", str(scene), "-o", str(tmp_path / "a")]) == 0
    assert main(["render", str(scene), "-o", str(tmp_path / "b"), "--set", "render.aovs=[]"]) == 0
    capsys.readouterr()
    chans, _ = read_aovs_exr(tmp_path / "a" / "aovs.exr")
    assert sorted(chans) == ["coverage", "depth.Z_m", "normal.X", "normal.Y", "normal.Z"]
    assert chans["depth.Z_m"].shape == (H, W)
    meta = json.loads((tmp_path / "a" / "meta.json").read_text())
    assert meta["aovs"]["file"] == "aovs.exr" and "camera-frame z" in meta["aovs"]["depth"]
    assert "ray the lens blocks is counted neither" in meta["aovs"]["coverage"]
    assert not (tmp_path / "b" / "aovs.exr").exists() and "aovs" not in json.loads(
        (tmp_path / "b" / "meta.json").read_text()
    )
    assert np.array_equal(
        read_exr(tmp_path / "a" / "image.exr")[0], read_exr(tmp_path / "b" / "image.exr")[0]
    )
    assert "aovs.exr" in OUTPUT_FILES


# --- Edges, and a filter wider than a pixel --------------------------------------------------
#
# Two half-planes seen by a pinhole, 32×24 px: the near one (z = 1 m) covers u < U1_PX, the far
# one (z = 3 m) v > V3_PX; the rest is empty. Pixel i spans [i − ½, i + ½) (K's cx = (W − 1)/2), so
# column round(U1_PX) is 0.3 covered by the near plane and row round(V3_PX) 0.6 by the far one.
EW, EH, ESPP = 32, 24, 256
Z_NEAR_M, Z_FAR_M = 1.0, 3.0
U1_PX, V3_PX = 11.8, 14.9
C1, R3 = round(U1_PX), round(V3_PX)  # the partly covered column and row
Q1, Q3 = U1_PX - (C1 - 0.5), (R3 + 0.5) - V3_PX  # their covered fractions, 0.3 and 0.6


def _edge_scene(rfilter="box"):
    fx = FOCAL_MM / SENSOR_MM * EW  # square pixels: fy = fx
    cx, cy = (EW - 1) / 2, (EH - 1) / 2
    x1 = (U1_PX - cx) / fx * Z_NEAR_M  # the near plane's right edge (u = U1_PX)
    y3 = (V3_PX - cy) / fx * Z_FAR_M  # the far plane's top edge (v = V3_PX; y points down)
    half = 20.0  # half the squares' side: their other edges lie far outside the view
    return {
        "name": "aov_edges",
        "render": {"spp": ESPP, "seed": 5, "integrator": "direct", "aovs": ["depth"], "filter": rfilter},
        "camera": {
            "model": "pinhole",
            "sensor": {"width_mm": SENSOR_MM, "resolution": [EW, EH]},
            "focal_length_mm": FOCAL_MM,
            "pose": {"position": [0, 0, 0], "look_at": [0, 0, 1], "up": [0, -1, 0]},
        },
        "objects": [
            {
                "type": "rectangle",
                "center": [x1 - half, 0, Z_NEAR_M],
                "size": [2 * half] * 2,
                "normal": [0, 0, -1],
            },
            {
                "type": "rectangle",
                "center": [0, y3 + half, Z_FAR_M],
                "size": [2 * half] * 2,
                "normal": [0, 0, -1],
            },
        ],
        "lights": [{"type": "constant", "radiance": 1.0}],
    }


def _regions():
    """Boolean H×W masks of the pixels wholly on the near plane, wholly on the far plane, wholly
    empty, and the partly covered ones (near plane/empty, far plane/empty, near/far)."""
    y, x = np.mgrid[0:EH, 0:EW]
    return {
        "near": x < C1,
        "far": (x > C1) & (y > R3),
        "empty": (x > C1) & (y < R3),
        "near_edge": (x == C1) & (y < R3),
        "far_edge": (x > C1) & (y == R3),
        "near_far": (x == C1) & (y > R3),
    }


def _aov_pass_with_film(data, rfilter):
    """The AOV pass of ``data`` on a film with ``rfilter`` (``"box"`` is what lenssim renders;
    another filter is the behaviour before the fix, kept here to show the tests can fail)."""
    from lenssim.rendering import aovs, renderer
    from lenssim.scene import to_mitsuba
    from lenssim.scene.loader import scene_from_data

    loaded = scene_from_data(data)
    geom = loaded.geometry()
    w, h = geom.resolution
    r = loaded.scene.render
    passes = renderer.plan_passes(w, h, r.spp, r.max_samples_per_pass)
    d = to_mitsuba.scene_dict(geom, loaded, passes[0])
    aovs.register()
    raw = renderer.render_dict(aovs.aov_scene_dict(d, to_mitsuba.film_dict(w, h, rfilter)), passes, r.seed)
    return aovs.develop(raw, r.aovs, geom)


def _out_of_range(z, cov):
    """Pixels whose depth lies outside [Z_NEAR_M, Z_FAR_M] (beyond float32 rounding: 16 ulp) or
    whose coverage lies outside [0, 1]."""
    fin = np.isfinite(z)
    bad_z = fin & ((z < Z_NEAR_M * (1 - F32_REL)) | (z > Z_FAR_M * (1 + F32_REL)))
    return bad_z | (cov < 0.0) | (cov > 1.0)


@pytest.fixture(scope="module", params=["lanczos", "gaussian"])
def edges(request, render_scene):
    res = render_scene(_edge_scene(request.param))
    return request.param, res


def test_edge_scene_geometry_is_as_computed(edges):
    """The K the tests' regions were computed with is the camera's."""
    _, res = edges
    fx = FOCAL_MM / SENSOR_MM * EW
    assert np.allclose(res.geometry.K, [[fx, 0, (EW - 1) / 2], [0, fx, (EH - 1) / 2], [0, 0, 1]])


def test_aovs_stay_within_the_surfaces_whatever_the_filter(edges):
    """A mean over hits is a convex combination of the hit surfaces' z, so every finite depth
    lies in [1, 3] m, and hits ⊂ passed gives coverage in [0, 1] (``coverage`` is not clipped:
    :func:`lenssim.rendering.aovs.develop`). The image's lanczos or gaussian filter must not reach
    the AOV pass (it renders on a box film)."""
    rfilter, res = edges
    z, cov = res.aovs["depth.Z_m"].astype(float), res.aovs["coverage"].astype(float)
    fin = np.isfinite(z)
    bad = _out_of_range(z, cov)
    print(
        f"\n{rfilter} scene: finite depth {z[fin].min():.6f}–{z[fin].max():.6f} m over {fin.sum()} px "
        f"(allowed [{Z_NEAR_M}, {Z_FAR_M}] ± 16 ulp), coverage {cov.min()}–{cov.max()}, "
        f"{bad.sum()} px out of range"
    )
    assert not bad.any()


def test_a_film_with_the_scenes_filter_would_fail_these_tests(variant):
    """The counter-check: the AOV pass on the image's own film (as before the fix) puts lanczos's
    depth outside [1, 3] m, and gaussian's blend of neighbours into pixels wholly on one plane."""
    from lenssim.rendering.renderer import set_variant

    set_variant(variant)
    lz = _aov_pass_with_film(_edge_scene("lanczos"), "lanczos")
    z, cov = lz["depth.Z_m"].astype(float), lz["coverage"].astype(float)
    bad = _out_of_range(z, cov)
    fin = np.isfinite(z)
    ga = _aov_pass_with_film(_edge_scene("gaussian"), "gaussian")["depth.Z_m"].astype(float)
    near = _regions()["near"]
    blend = np.abs(ga[near] - Z_NEAR_M).max()
    print(
        f"\nlanczos film: depth {z[fin].min():.4f}–{z[fin].max():.4f} m, coverage {cov.min():.4f}–"
        f"{cov.max():.4f}, {bad.sum()} px out of range; gaussian film: pixels wholly on the 1 m "
        f"plane read up to {blend:.4f} m off"
    )
    assert bad.sum() > 0
    assert blend > 100 * F32_REL * Z_NEAR_M


def test_aov_pass_traces_the_image_pass_rays(variant):
    """The rays of the image pass (lanczos film) and of the AOV pass (box film) are the same, sample
    by sample, and each sample's ray goes through its own pixel (Mitsuba's SamplingIntegrator draws
    the film position as pixel + U[0, 1)² whatever the filter: src/render/integrator.cpp,
    render_sample): so a box-filtered AOV is the mean over the pixel's own rays."""
    import drjit as dr
    import mitsuba as mi

    from lenssim.rendering import aovs, renderer
    from lenssim.scene import to_mitsuba
    from lenssim.scene.loader import scene_from_data

    renderer.set_variant(variant)
    data = _edge_scene("lanczos")
    data["render"]["spp"] = 4
    loaded = scene_from_data(data)
    geom = loaded.geometry()
    w, h = geom.resolution
    d = to_mitsuba.scene_dict(geom, loaded, 4)
    recorded = []

    class Recorder(mi.SamplingIntegrator):
        def __init__(self, props):
            super().__init__(props)

        def sample(self, scene, sampler, ray, medium=None, active=True):
            recorded[-1].append((mi.Point3f(ray.o), mi.Vector3f(ray.d)))
            return mi.Spectrum(0.0), mi.Bool(True), []

    mi.register_integrator("lenssim_test_ray_recorder", lambda props: Recorder(props))
    rays = []
    for scene_d in (d, aovs.aov_scene_dict(d, to_mitsuba.film_dict(w, h, "box"))):
        assert scene_d["sensor"]["film"]["rfilter"]["type"] == ("lanczos" if not rays else "box")
        recorded.append([])
        mi.render(
            mi.load_dict({**scene_d, "integrator": {"type": "lenssim_test_ray_recorder"}}), seed=7, spp=4
        )
        ((o, dvec),) = recorded[-1]
        dr.eval(o, dvec)
        n = w * h * 4  # a pinhole's origin is one point: broadcast it
        rays.append(
            np.concatenate([np.broadcast_to(np.array(o), (3, n)), np.broadcast_to(np.array(dvec), (3, n))])
        )
    same = np.array_equal(rays[0], rays[1])
    # Wavefront order: sample k belongs to pixel k // spp, row-major. The ray's pixel position.
    K = geom.K
    dx, dy, dz = rays[1][3:6]
    u, v = K[0, 0] * dx / dz + K[0, 2], K[1, 1] * dy / dz + K[1, 2]
    pix = np.arange(w * h * 4) // 4
    own = (np.floor(u + 0.5) == pix % w) & (np.floor(v + 0.5) == pix // w)
    print(
        f"\nrays of the lanczos image pass == rays of the box AOV pass: {same}; "
        f"rays inside their own pixel: {own.mean():.4f}"
    )
    assert rays[0].shape == (6, w * h * 4)
    assert same
    # A ray within float32 rounding of a pixel's border may land on either side of it.
    near_border = (np.abs((u + 0.5) % 1.0 - 0.5) > 0.5 - 1e-4) | (np.abs((v + 0.5) % 1.0 - 0.5) > 0.5 - 1e-4)
    assert np.all(own | near_border)


def test_partly_covered_pixels_read_their_covered_fraction_and_the_surface_z(edges):
    """Coverage of a pixel partly on a plane is the covered fraction q of its area: each of the
    ESPP samples (independent sampler, uniform in the pixel under the box) hits with probability
    q, so coverage·ESPP ~ Binomial(ESPP, q) and |coverage − q| ≤ 5·√(q(1 − q)/ESPP) (5 σ,
    two-sided Gaussian tail 5.7e-7 a pixel; over these 42 pixels a false alarm ≈ 2e-5). Their
    depth is the plane's z (the mean over hits only, not a blend with the misses: a mean over all
    samples would read q·z). Where
    both planes share a pixel, depth is the mean of the hits' z: Z_far − (Z_far − Z_near)·f̂ with
    f̂ ~ Binomial(ESPP, Q1)/ESPP, so |depth − (Z_far − 2 Q1)| ≤ 2 m · 5·√(Q1(1 − Q1)/ESPP).
    Wholly covered or empty pixels read exactly 1 or 0 and their plane's z."""
    rfilter, res = edges
    z, cov = res.aovs["depth.Z_m"].astype(float), res.aovs["coverage"].astype(float)
    reg = _regions()
    lines = []
    for name, q, z_expect in (("near_edge", Q1, Z_NEAR_M), ("far_edge", Q3, Z_FAR_M)):
        m = reg[name]
        tol = N_SIGMA * math.sqrt(q * (1 - q) / ESPP)
        cov_err = np.abs(cov[m] - q).max()
        z_err = np.abs(z[m] - z_expect).max()
        lines.append(
            f"{name}: {m.sum()} px, coverage {cov[m].min():.3f}–{cov[m].max():.3f} "
            f"(q = {q:.2f}, 5σ = {tol:.3f}), "
            f"max |depth − {z_expect}| = {z_err:.1e} m"
        )
        assert np.all(np.abs(cov[m] - q) <= tol), (name, cov_err, tol)
        assert z_err <= F32_REL * z_expect
    m = reg["near_far"]
    blend_expect = Z_FAR_M - (Z_FAR_M - Z_NEAR_M) * Q1
    blend_tol = (Z_FAR_M - Z_NEAR_M) * N_SIGMA * math.sqrt(Q1 * (1 - Q1) / ESPP)
    blend_err = np.abs(z[m] - blend_expect).max()
    lines.append(
        f"near_far: {m.sum()} px, depth max |error| {blend_err:.3f} m vs {blend_expect:.2f} m "
        f"(tolerance {blend_tol:.3f})"
    )
    print(f"\n{rfilter} scene, {ESPP} spp:\n  " + "\n  ".join(lines))
    assert np.all(cov[m] == 1.0)
    assert blend_err <= blend_tol
    for name, c, z_expect in (("near", 1.0, Z_NEAR_M), ("far", 1.0, Z_FAR_M), ("empty", 0.0, math.inf)):
        m = reg[name]
        assert np.all(cov[m] == c), name
        if math.isinf(z_expect):
            assert np.all(np.isinf(z[m]))
        else:
            assert np.abs(z[m] - z_expect).max() <= F32_REL * z_expect, name


BAD = [
    ("[albedo]", "render.aovs[0]", "input should be 'depth' or 'normal'"),
    ("[depth, depth]", "render.aovs", "at most once, got depth twice"),
    ("depth", "render.aovs", "valid list"),
    ("{depth: 1}", "render.aovs", "valid list"),
]


@pytest.mark.parametrize("value,key,words", BAD, ids=[b[0] for b in BAD])
def test_bad_aovs_value_is_one_line_exit_2(tmp_path, capsys, value, key, words):
    scene = tmp_path / "s.yaml"
    scene.write_text(f"name: s\nrender: {{aovs: {value}}}\n")
    code = main(["render", str(scene), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    print(err)
    assert code == 2
    assert len(err.splitlines()) == 1
    assert err.startswith(f"{scene}:2: {key}: ") and words in err, err
    assert not (tmp_path / "out").exists()


def test_aovs_with_tiles_is_refused_before_rendering(tmp_path, capsys):
    import yaml

    scene = tmp_path / "s.yaml"
    scene.write_text(yaml.safe_dump(_plane_scene()))
    code = main(["render", str(scene), "-o", str(tmp_path / "out"), "--tiles", "2"])
    err = capsys.readouterr().err.strip()
    print(err)
    assert code == 2 and len(err.splitlines()) == 1 and "render.aovs" in err


def test_lens_system_depth_is_z_from_the_entrance_pupil(render_scene):
    """A real lens (the double Gauss) whose entrance pupil lies E = 19.9 mm behind its first vertex
    (paraxial, :func:`lenssim.optics.lens_trace.first_order`). Its rays leave the front glass, at
    camera z from E − sag(rim) to E if the pose's position is the pupil. Two fronto-parallel planes
    pin that: P1 just in front of the first vertex (z = E + 1 mm) and P0 inside the lens, behind
    every ray origin (z = E − sag(rim) − 1 mm). With the pupil at the pose, no ray can reach P0
    and every ray that leaves the lens hits P1, so coverage is 1 (rays the lens blocks carry no
    length and are counted neither way: the plugin samples a disc larger than the pupil) and
    depth.Z_m = E + 1 mm within float32 rounding, wherever on the front glass the ray starts.
    Had the camera centre been another point of the lens, the same planes would read otherwise:
    the first vertex (rays start at z ≤ 0, hit P0), the last vertex
    or the sensor (rays start beyond P1: nothing hit), each off by far more than the tolerance."""
    from lenssim.optics import lens_trace as lt
    from lenssim.optics.lens_files import load_lens

    lens = lt.lens_camera(load_lens({"file": "double_gauss_50mm"}), focus_distance_m=Z0_M)
    s0 = lens.surfaces[0]
    c, r = s0.curvature_per_mm, s0.semi_diameter_mm
    sag_mm = c * r * r / (1 + math.sqrt(1 - (1 + s0.conic) * c * c * r * r))
    e_mm = lens.first_order.entrance_pupil_position_mm  # pupil behind the first vertex
    z1_mm, z0_mm = e_mm + 1.0, e_mm - sag_mm - 1.0
    data = _plane_scene(tilt_deg=0.0)
    data["objects"] = [
        {"type": "rectangle", "center": [0, 0, z * 1e-3], "size": [1.0, 1.0], "normal": [0, 0, -1]}
        for z in (z0_mm, z1_mm)
    ]
    cam = data["camera"]
    cam.pop("focal_length_mm")
    cam.update(model="lens_system", lens={"file": "double_gauss_50mm"}, focus_distance_m=Z0_M)
    res = render_scene(data)
    z, cov = res.aovs["depth.Z_m"].astype(float), res.aovs["coverage"]
    expect_m, tol_m = z1_mm * 1e-3, F32_REL * z1_mm * 1e-3
    err = np.abs(z - expect_m).max()

    def reads_mm(centre_mm):
        """What the planes read with the camera centre at lens z = centre_mm (the front glass at
        camera z from centre − sag to centre)."""
        if centre_mm - sag_mm > z1_mm:
            return math.inf  # every ray starts beyond P1
        return z0_mm if centre_mm < z0_mm else z1_mm

    others = {
        "first vertex": 0.0,
        "last vertex": lens.surfaces[-1].z_mm,
        "sensor": lens.sensor_z_mm,
    }
    print(
        f"\nlens_system: pupil {e_mm:.3f} mm behind the first vertex, front sag {sag_mm:.3f} mm; "
        f"P0 at {z0_mm:.3f} mm, P1 at {z1_mm:.3f} mm; coverage {cov.min():.3f}–{cov.max():.3f}; "
        f"max |depth.Z_m − P1| = {err:.2e} m (tolerance {tol_m:.1e} m); other centres would read "
        + ", ".join(f"{k} {reads_mm(v):.3f} mm" for k, v in others.items())
    )
    assert reads_mm(e_mm) == z1_mm
    for name, centre in others.items():
        assert abs(reads_mm(centre) - z1_mm) * 1e-3 > 1000 * tol_m, name
    assert np.all(cov == 1.0)
    assert err <= tol_m
