"""Depth and normal AOVs (``render.aovs``), rendered in a pass of their own.

Why a pass of its own. Mitsuba's ``aov`` integrator wrapping the scene's integrator leaves the
RGB channels bit-identical on an ``rgb`` film, but its AOVs are plain means over a pixel's samples
with 0 for a sample that hits nothing, and it offers no coverage channel (an ``rgba`` film would
give one, but it changes the RGB bits: 666 of 768 pixels differed by up to 6e-8 in a 32×24 test).
A pixel half on an edge would then read half the depth. So lenssim traces the same camera rays
(same sensor, sampler, seed and passes as the image) a second time through a small integrator,
``lenssim_aov``, that intersects the scene once and writes, per sample, the coverage (1 on a hit,
0 on a miss), the hit point and the shading normal, all as AOV channels (unweighted by the
camera's radiometric weight, and never converted as colour, in RGB and spectral variants alike).
Dividing by the coverage gives the mean over the pixel's *hits*; the image pass is not touched,
so ``image.exr`` is bit-identical with and without AOVs.

Box filter, whatever ``render.filter``: the AOV pass's film always has a box filter, so every
channel is the plain mean over the samples drawn inside the pixel (the same rays as the image:
Mitsuba draws a film position as pixel + U[0, 1)² before the filter is consulted). A filter wider
than a pixel would mix neighbours' samples, and lanczos's or mitchell's negative lobes would turn
the mean over hits into an extrapolation (a depth nearer or farther than every surface). With the
box, hits ≤ passed sample by sample, so ``coverage`` lies in [0, 1] by construction (not clipped).

Channels of ``aovs.exr`` (float32):

- ``coverage``: fraction of the pixel's samples whose ray hit a surface, in [0, 1] (of the rays
  that leave the camera: a ``lens_system`` ray its lens blocks is not counted);
- ``depth.Z_m`` (``depth``): camera-frame z of the hit point in metres (OpenCV frame, z forward
  from the camera's pose position: the pinhole, or the thin lens's centre), the mean over the
  pixel's hits, ``inf`` where nothing was hit. For a pinhole this is Z, not the distance along the
  ray (that is Z / cos θ);
- ``normal.X``, ``normal.Y``, ``normal.Z`` (``normal``): world-space shading normal, mean over
  the hits (not renormalised: a pixel on a crease holds a shorter vector), 0 where nothing was hit.

Time: in a scene with moving objects the AOV pass renders the same time slices, and the means run
over every slice's hits (the exposure's mean position); with camera motion z is in the frame of
the camera's pose at t = 0. The AOVs do not see the camera's ray weight: under a rolling shutter
a slice's band of rows is a few rows taller than the rows it exposes (weight 0 in the image), and
those rows' AOVs include that slice too.

lens_system: z is measured from the entrance pupil (the pose's position); a ray the lens blocks
has no length and counts neither as a hit nor as a miss (``tests/test_aovs.py``).
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np

INTEGRATOR_NAME = "lenssim_aov"
#: The integrator's AOV channels, in order.
RAW_CHANNELS = ("hit", "passed", "p.x", "p.y", "p.z", "n.x", "n.y", "n.z")
#: ``aovs.exr`` channels of each ``render.aovs`` name.
CHANNELS = {"depth": ("depth.Z_m",), "normal": ("normal.X", "normal.Y", "normal.Z")}


def register() -> None:
    """Register ``lenssim_aov`` for the current variant (redo after every ``mi.set_variant``)."""

    class LenssimAOV(mi.SamplingIntegrator):
        """First-hit coverage, position and shading normal as AOVs; black image."""

        def __init__(self, props):
            super().__init__(props)

        def sample(self, scene, sampler, ray, medium=None, active=True):
            si = scene.ray_intersect(ray, active)
            hit = active & si.is_valid()
            one = dr.select(hit, mi.Float(1.0), mi.Float(0.0))
            # A lens_system ray the lens blocked has no length (plugin._BLOCKED_RAY_MAXT): it
            # is no sample of the scene, so it counts neither as a hit nor as a miss.
            passed = dr.select(active & (ray.maxt > 0.0), mi.Float(1.0), mi.Float(0.0))
            p = dr.select(hit, si.p, mi.Point3f(0.0))
            n = dr.select(hit, si.sh_frame.n, mi.Normal3f(0.0))
            return mi.Spectrum(0.0), mi.Bool(True), [one, passed, p.x, p.y, p.z, n.x, n.y, n.z]

        def aov_names(self):
            return list(RAW_CHANNELS)

        def to_string(self):
            return "LenssimAOV[]"

    mi.register_integrator(INTEGRATOR_NAME, lambda props: LenssimAOV(props))


def aov_scene_dict(scene_dict: dict, film: dict) -> dict:
    """The image pass's scene dictionary with the AOV integrator and ``film`` (an ``rgb`` hdrfilm
    of the same size and crop) in place of its own."""
    d = dict(scene_dict)
    d["integrator"] = {"type": INTEGRATOR_NAME}
    sensor = dict(d["sensor"])
    crop = {k: v for k, v in sensor["film"].items() if k.startswith("crop_")}
    sensor["film"] = {**film, **crop}
    d["sensor"] = sensor
    return d


def develop(raw: np.ndarray, names, geom, unit_m: float = 1.0) -> dict[str, np.ndarray]:
    """The ``aovs.exr`` channels from the AOV pass's H×W×(3 + 7) image.

    Parameters
    ----------
    raw
        The AOV pass's image: 3 (black) colour channels, then :data:`RAW_CHANNELS` (each the
        mean over the pixel's samples, on a box-filtered film).
    names
        ``render.aovs``.
    geom
        The camera's :class:`lenssim.camera.geometry.CameraGeometry` (its pose gives z).
    unit_m
        Metres per scene unit (a ``mitsuba_scene`` in other units).
    """
    a = np.asarray(raw, dtype=np.float64)[..., 3:]
    hits, passed = a[..., 0], a[..., 1]
    hit = hits > 0
    safe = np.where(hit, hits, 1.0)[..., None]
    # Not clipped: with the box film hits ≤ passed in every pixel (sums of the same samples, the
    # hits a subset), so a value outside [0, 1] would be a bug to see, not to hide.
    cov = np.where(passed > 0, hits / np.where(passed > 0, passed, 1.0), 0.0)
    out: dict[str, np.ndarray] = {"coverage": cov.astype(np.float32)}
    if "depth" in names:
        p_m = a[..., 2:5] / safe * unit_m
        z = geom.world_to_camera(p_m.reshape(-1, 3))[:, 2].reshape(hits.shape)
        out["depth.Z_m"] = np.where(hit, z, np.inf).astype(np.float32)
    if "normal" in names:
        n = np.where(hit[..., None], a[..., 5:8] / safe, 0.0)
        for i, c in enumerate("XYZ"):
            out[f"normal.{c}"] = n[..., i].astype(np.float32)
    return out
