"""lenssim.camera.motion: poses at time t, the geodesic second pose, shutters and the slice rule."""

from __future__ import annotations

import numpy as np
import pytest

from lenssim.camera import motion
from lenssim.camera.geometry import look_at_rotation
from lenssim.scene.loader import scene_from_data

ROT_TOL = 1e-12


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    return motion.rotation_from_vector(rng.normal(size=3) * 0.8)


def test_rotation_vector_round_trips_including_half_turns():
    rng = np.random.default_rng(1)
    for _ in range(50):
        r = rng.normal(size=3)
        r *= rng.uniform(0.0, np.pi - 1e-3) / np.linalg.norm(r)
        assert np.allclose(motion.vector_from_rotation(motion.rotation_from_vector(r)), r, atol=1e-9)
    half = motion.rotation_from_vector(np.array([0.0, np.pi, 0.0]))
    assert np.allclose(np.abs(motion.vector_from_rotation(half)), [0.0, np.pi, 0.0], atol=1e-7)


def test_second_pose_is_reached_along_the_geodesic_at_a_constant_rate():
    """R(t) = Rot(ω t)·R₀ with ω = log(R₁R₀ᵀ)/t_end: R(t_end) = R₁, and R(t_end/2) is the geodesic
    midpoint (its angle to R₀ equals its angle to R₁, half the total) — Shoemake's slerp."""
    rng = np.random.default_rng(2)
    for _ in range(10):
        r0, r1 = _random_rotation(rng), _random_rotation(rng)
        c0, c1 = rng.normal(size=3), rng.normal(size=3)
        m = motion.camera_motion_from_poses(r0, c0, r1, c1, 0.25)
        rot_end, c_end = motion.camera_pose_at(m, r0, c0, 0.25)
        assert np.abs(rot_end - r1).max() < 1e-9 and np.allclose(c_end, c1)
        mid, c_mid = motion.camera_pose_at(m, r0, c0, 0.125)

        def angle(a, b):
            return np.linalg.norm(motion.vector_from_rotation(a @ b.T))

        total = angle(r1, r0)
        assert angle(mid, r0) == pytest.approx(total / 2, abs=1e-9)
        assert angle(r1, mid) == pytest.approx(total / 2, abs=1e-9)
        assert np.allclose(c_mid, (c0 + c1) / 2)


def test_object_motion_turns_about_its_centre_and_translates():
    m = motion.Motion(
        velocity_m_s=np.array([1.0, 0, 0]),
        angular_velocity_rad_s=np.array([0, 0, np.pi / 2]),
        center_m=np.array([0.0, 0.0, 2.0]),
    )
    # After 1 s: a quarter turn about z through (0, 0, 2), then 1 m along x.
    assert np.allclose(m.apply(np.array([[1.0, 0.0, 2.0]]), 1.0), [[1.0, 1.0, 2.0]])
    assert np.allclose(m.apply(np.array([[0.0, 0.0, 2.0]]), 0.5), [[0.5, 0.0, 2.0]])


def test_rolling_rows_start_at_v_readout_over_h_and_the_frame_ends_after_the_last_row():
    sh = motion.Shutter(exposure_s=0.01, height_px=480, readout_s=1 / 30)
    assert sh.row_start_s(0) == 0.0
    assert sh.row_start_s(240) == pytest.approx(1 / 60)
    assert sh.frame_end_s == pytest.approx(479 / 480 / 30 + 0.01)
    up = motion.Shutter(exposure_s=0.01, height_px=480, readout_s=1 / 30, bottom_to_top=True)
    assert up.row_start_s(479) == 0.0


@pytest.mark.parametrize("readout_s", [0.0, 0.004, 0.05])
def test_slice_weights_add_up_to_one_for_every_row(readout_s):
    sh = motion.Shutter(exposure_s=0.01, height_px=37, readout_s=readout_s)
    starts = sh.row_start_s(np.arange(37))
    for n in (1, 3, 17, 64):
        total = sum(
            motion.slice_weight(starts, sh.exposure_s, a, b)
            for a, b in motion.slice_bounds(sh.frame_end_s, n)
        )
        assert np.allclose(total, 1.0, atol=ROT_TOL)


def test_default_slices_keep_the_step_below_half_a_pixel():
    for path in (0.3, 1.0, 7.9, 100.0):
        n = motion.default_time_slices(path)
        assert path / n <= motion.MAX_SLICE_STEP_PX and (n == 1 or path / (n - 1) > motion.MAX_SLICE_STEP_PX)
    assert motion.default_time_slices(1e9) == motion.MAX_DEFAULT_TIME_SLICES


def _scene(**camera) -> dict:
    return {
        "render": {"spp": 1},
        "camera": {
            "model": "pinhole",
            "focal_length_mm": 20.0,
            "exposure_s": 0.01,
            "sensor": {"width_mm": 6.4, "resolution": [64, 48]},
            **camera,
        },
        "objects": [
            {"type": "sphere", "center": [0, 0, 2], "radius": 0.1, "motion": {"velocity_m_s": [1, 0, 0]}}
        ],
    }


def test_plan_from_a_scene_counts_slices_from_the_projected_path():
    """fx = 200 px; 1 m/s for 10 ms at 2 m moves the centre fx·v·T/Z = 1 px: 2 slices."""
    loaded = scene_from_data(_scene())
    plan = motion.plan_time(loaded.scene, loaded.geometry())
    assert plan.path_px == pytest.approx(1.0, rel=1e-9)
    assert plan.time_slices == 2 and plan.timed and plan.camera.is_static
    rec = plan.record()
    assert rec["exposure_interval_s"] == [0.0, 0.01] and rec["shutter"]["type"] == "global"
    assert rec["object_motion"]["0"]["center"] == [0.0, 0.0, 2.0]


def test_plan_second_pose_gives_the_rotation_between_the_two_look_ats():
    to = {"position": [0.1, 0.0, 0.0], "look_at": [1.0, 0.0, 2.0], "up": [0.0, -1.0, 0.0]}
    loaded = scene_from_data(_scene(motion={"to": to}, shutter={"type": "rolling", "readout_s": 0.02}))
    geom = loaded.geometry()
    plan = motion.plan_time(loaded.scene, geom)
    t_end = 47 / 48 * 0.02 + 0.01
    assert plan.shutter.frame_end_s == pytest.approx(t_end)
    rot, c = motion.camera_pose_at(plan.camera, geom.R.T, geom.center_m, t_end)
    r1 = look_at_rotation(to["position"], to["look_at"], to["up"])
    assert np.abs(rot - np.asarray(r1).T).max() < 1e-9 and np.allclose(c, to["position"])


# --- half turns (review finding: the "antipodal" second pose had an undocumented axis) -----------
POSE = {"position": [0.0, 0.0, 0.0], "look_at": [0.0, 0.0, 1.0], "up": [0.0, -1.0, 0.0]}


def test_a_half_turn_is_a_rotation_vector_with_its_largest_component_positive():
    """At θ = π, R is the same about k and −k: the documented choice is the one whose first
    non-zero component is positive (here always −π·k), and it still maps back to R."""
    for k in ([-0.6, 0.8, 0.0], [0.0, 0.0, -1.0], [-1.0, -2.0, 2.0], [0.0, -1.0, 1.0]):
        k = np.asarray(k) / np.linalg.norm(k)
        half = motion.rotation_from_vector(np.pi * k)
        r = motion.vector_from_rotation(half)
        print(f"k = {k}, vector = {r}")
        assert np.allclose(r, -np.pi * k, atol=1e-7)
        assert np.abs(motion.rotation_from_vector(r) - half).max() < 1e-9


def test_turn_angle_is_accurate_near_zero_and_half_turns():
    """atan2(|antisym|/2, (tr R − 1)/2) loses no digits at either end (acos of the trace would
    lose half of them): a turn 1e-9 rad short of π reads 180° − 5.73e-8°."""
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    for theta in (1e-9, 1.0, np.pi - 1e-9, np.pi):
        deg = motion.turn_angle_deg(motion.rotation_from_vector(theta * axis))
        print(f"θ = {theta!r} rad: {deg!r}°")
        assert deg == pytest.approx(np.degrees(theta), abs=1e-12, rel=1e-9)


@pytest.mark.parametrize(
    "to, turn",
    [
        ({**POSE, "look_at": [0.0, 0.0, -1.0]}, "about y (looking back)"),
        ({**POSE, "up": [0.0, 1.0, 0.0]}, "about the view axis (upside down)"),
    ],
)
def test_a_second_pose_turned_180_degrees_is_refused_at_motion_to(to, turn):
    """A half turn has two equally short paths (either way about its axis): no geodesic is
    "the" one, so the scene is refused at camera.motion.to, and so is the API call."""
    from lenssim.scene.loader import SceneError

    with pytest.raises(SceneError) as err:
        scene_from_data(_scene(pose=POSE, motion={"to": to}))
    print(turn, "->", err.value)
    assert err.value.key == "camera.motion.to"
    assert "turns the camera 180° from camera.pose, a half turn" in err.value.message, err.value
    assert "angular_velocity_deg_s" in err.value.message
    r0 = look_at_rotation(POSE["position"], POSE["look_at"], POSE["up"]).T
    r1 = look_at_rotation(to["position"], to["look_at"], to["up"]).T
    with pytest.raises(ValueError, match="half turn has two equally short paths"):
        motion.camera_motion_from_poses(r0, np.zeros(3), r1, np.zeros(3), 0.01)


def test_a_turn_just_inside_the_margin_is_refused_and_just_outside_it_is_followed():
    """HALF_TURN_MARGIN_DEG = 1e-3°: 179.9995° is refused; 179.99° is followed along its (unique)
    geodesic, reaching the second pose with its midpoint 89.995° from both ends."""
    r0 = np.eye(3)
    y = np.array([0.0, 1.0, 0.0])
    near = motion.rotation_from_vector(np.radians(179.9995) * y)
    with pytest.raises(ValueError, match="turned 179.9995°"):
        motion.camera_motion_from_poses(r0, np.zeros(3), near, np.zeros(3), 1.0)
    r1 = motion.rotation_from_vector(np.radians(179.99) * y)
    m = motion.camera_motion_from_poses(r0, np.zeros(3), r1, np.zeros(3), 1.0)
    end, _ = motion.camera_pose_at(m, r0, np.zeros(3), 1.0)
    mid, _ = motion.camera_pose_at(m, r0, np.zeros(3), 0.5)
    assert np.abs(end - r1).max() < 1e-9
    assert motion.turn_angle_deg(mid) == pytest.approx(89.995, abs=1e-9)
    assert motion.turn_angle_deg(r1 @ mid.T) == pytest.approx(89.995, abs=1e-9)


#: Blocks of the 32 × 24 image (8 × 6 px each, n = 48 pixels) whose mean difference is tested.
_BLOCK = (8, 6)
#: Float32 rounding allowance on a block's mean difference, relative to the block's mean: each
#: pixel is a float32 sum over 32 spp × 8 slices = 256 samples, the two variants adding them in
#: their own order, so their sums may differ by up to 256·2⁻²⁴ ≈ 1.5e-5 of the value even where no
#: sample is random (a cube face lit only by the constant light is exactly ρ·L in both).
_ROUNDING_REL = 256 * 2.0**-24


def _rotating_cube(angular_velocity_deg_s) -> dict:
    return {
        "render": {"spp": 32, "seed": 0, "integrator": "path", "max_depth": 3, "time_slices": 8},
        "camera": {
            "model": "pinhole",
            "focal_length_mm": 36.0,
            "exposure_s": 0.1,
            "sensor": {"width_mm": 36.0, "resolution": [32, 24]},
            "pose": {"position": [0, 0, 0], "look_at": [0, 0, 1], "up": [0, -1, 0]},
        },
        "objects": [
            {
                "type": "rectangle",
                "center": [0, 0, 3.0],
                "size": [10, 10],
                "normal": [0, 0, -1],
                "reflectance": 0.5,
            },
            {
                "type": "cube",
                "center": [0, 0, 2.0],
                "size": [0.8, 0.8, 0.8],
                "rotate": {"axis": [1, 1, 0], "angle_deg": 30.0},
                "reflectance": 0.8,
                "motion": {"angular_velocity_deg_s": angular_velocity_deg_s},
            },
        ],
        "lights": [{"type": "constant", "radiance": 1.0}],
    }


def _block_t(diff: np.ndarray, level: np.ndarray) -> np.ndarray:
    """Each 8 × 6 block's mean pixel difference over its standard error (per channel), the
    error floored at the float32 rounding allowance of the block's mean ``level``."""
    h, w, c = diff.shape
    bw, bh = _BLOCK

    def blocks(a):
        return a.reshape(h // bh, bh, w // bw, bw, c).transpose(0, 2, 1, 3, 4).reshape(-1, bh * bw, c)

    d, lv = blocks(diff), blocks(level)
    n = d.shape[1]
    se = np.maximum(d.std(axis=1, ddof=1) / np.sqrt(n), _ROUNDING_REL * np.abs(lv.mean(axis=1)))
    return d.mean(axis=1) / se


def test_a_rotating_cube_renders_in_scalar_rgb_as_in_llvm_within_monte_carlo_noise(variant):
    """A cube turning 60° about z (and 60° about x) during a 0.1 s exposure, in 8 time slices:
    scalar_rgb (the mesh's vertex buffer is a ``drjit.scalar.ArrayXf`` there, attack3 #2) against
    the JIT variant.

    Monte Carlo argument (as in tests/camera/test_lens_system_variants.py): the two renders use
    different seeds (0 and 1), so every pixel is an independent estimate in each and the pixel
    differences dᵢ = Sᵢ − Aᵢ are independent with mean 0 where the two renders agree. A block's
    mean difference over its n = 48 pixels divided by its standard error s_d/√n follows Student's
    t with 47 degrees of freedom (heteroscedastic dᵢ: approximately, by the central limit
    theorem); the error is floored at the float32 rounding allowance ``_ROUNDING_REL`` of the
    block's level where a block has no sampling noise. 16 blocks × 3 channels = 48 tests, bound:
    the two-sided t quantile at a family-wise false-alarm rate of 1e-3 (Bonferroni), |t| < 4.73.
    The test's power is shown on the same data: the scalar render against the JIT render of the
    cube turning the other way (a transposed rotation, the likeliest wrong pose) must exceed the
    bound (measured |t| ≈ 9 for seeds 1 and 2); against a cube that does not turn it is printed
    (≈ 5.6: a difference confined to the edge pixels of a few blocks).
    """
    from scipy import stats

    from lenssim.api import render

    turning = scene_from_data(_rotating_cube([600.0, 0.0, 600.0]))
    jit = render(turning, variant=variant).image.astype(np.float64)
    scalar_loaded = scene_from_data(_rotating_cube([600.0, 0.0, 600.0]), overrides=["render.seed=1"])
    scalar = render(scalar_loaded, variant="scalar_rgb").image.astype(np.float64)
    backwards = scene_from_data(_rotating_cube([-600.0, 0.0, -600.0]))
    back = render(backwards, variant=variant).image.astype(np.float64)
    still = render(scene_from_data(_rotating_cube([0.0, 0.0, 0.0])), variant=variant).image.astype(np.float64)
    t = _block_t(scalar - jit, jit)
    t_back = _block_t(scalar - back, back)
    t_still = _block_t(scalar - still, still)
    bound = float(stats.t.isf(0.5e-3 / t.size, _BLOCK[0] * _BLOCK[1] - 1))
    ratio = scalar.mean(axis=(0, 1)) / jit.mean(axis=(0, 1))
    print(
        f"scalar_rgb / {variant} image mean per channel {np.round(ratio, 4).tolist()}; largest |t| of "
        f"{t.size} block means {np.abs(t).max():.2f} (bound {bound:.2f}); against the cube turning "
        f"backwards {np.abs(t_back).max():.1f}, against the still cube {np.abs(t_still).max():.1f}"
    )
    assert np.abs(t).max() < bound
    assert np.abs(t_back).max() > bound
