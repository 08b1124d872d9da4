"""Rows of a film rendered by themselves, bit for bit as the whole film renders them.

A tiled render (:mod:`lenssim.tiles`) splits the image into row bands. Rendering a band through
a film crop window gives other numbers than the same rows of the whole film, for three reasons
read in Mitsuba 3.9's ``SamplingIntegrator::render`` (``src/render/integrator.cpp``, JIT branch)
and ``PCG32Sampler::seed`` (``src/render/sampler.cpp``):

1. the sampler seeds lane ``i`` of the wavefront with ``sample_tea_32(base_seed + seed, i)``, and
   ``i`` counts from 0 inside the crop window, not from the film's first sample;
2. the camera receives ``fmadd(pixel + ξ, 1 / crop_size, −crop_offset / crop_size)``, which rounds
   differently from the whole film's ``(pixel + ξ) / film_size``;
3. the samples of a pixel are summed into the image block in lane order, in packets and in
   thread blocks that start at lane 0: a band whose first lane is elsewhere groups the partial sums
   of a pixel differently (floating-point addition is not associative). Measured: a band of a
   gaussian-filtered film at 3 spp, its lanes not aligned, differs; aligned to 16 lanes (this
   machine's AVX-512 packets) or more, it does not.

:func:`render_rows` is Mitsuba's JIT ``render`` / ``render_sample`` written out in Python with
those three things taken from the whole film: the lanes carry their global sample index (the
first lane of the wavefront moved back to a multiple of :data:`ALIGN_LANES`, the lanes before the
band inactive), a sampler (:func:`sampler_class`) that is Mitsuba's ``independent`` seeded with the
global index, the uncropped film's scale, and a full-size image block. The integrator's own
``sample`` (the C++ ``path`` or ``direct``) traces the rays. A reconstruction filter wider than a
pixel also needs the samples of the rows next to the band: they are traced too (their own pixels
are dropped). So the band's rows equal, bit for bit, the rows of ``mi.render`` on the whole film
(``tests/test_tiles.py``), for any band, in the variants whose arrays are JIT arrays, as far as
the whole film's render is itself reproducible (below).

Limits, said where they are checked (:func:`exact_rows_reason`): the scalar variants render in
spiral blocks seeded by block index (``render_block``), the other samplers (stratified,
multijitter, orthogonal, ldsampler) seed by pixel and permutation and are not reproduced here, and
a film with ``sample_border`` shifts the lanes. Mitsuba itself adds a pixel's samples with atomic
adds, and drjit runs a launch as blocks of lanes on several threads: a pixel whose samples fall in
two blocks (a sample count that is not a power of two) is summed in the order the threads finish
and can differ in its last bit between two untiled renders (seen at 24×18 and 161×121, 5 spp), and
a band can only be as reproducible as that. With a filter wider than a pixel it is worse: two
untiled 24×18 gaussian-filtered renders differed in the last bit in up to 79 of 432 pixels.
"""

from __future__ import annotations

import re

import numpy as np

from lenssim.rendering.variant import configure_libllvm

configure_libllvm()  # before drjit is imported anywhere below

import drjit as dr  # noqa: E402
import mitsuba as mi  # noqa: E402

__all__ = ["ALIGN_LANES", "dict_base_seed", "exact_rows_reason", "render_rows", "sampler_class"]

#: The first lane of a band's wavefront is moved back to a multiple of this, so that its packets
#: and drjit's thread blocks (16384 lanes in the LLVM backend) start where the whole film's do.
ALIGN_LANES = 1 << 16

_CLASSES: dict[str, type] = {}


def exact_rows_reason(variant: str, sampler: str) -> str | None:
    """Why :func:`render_rows` cannot reproduce the whole film's rows here, or None when it can.

    Examples
    --------
    >>> exact_rows_reason("llvm_ad_rgb", "independent") is None
    True
    >>> exact_rows_reason("scalar_rgb", "independent")
    'the scalar variants seed their samplers by spiral block'
    """
    if variant.startswith("scalar"):
        return "the scalar variants seed their samplers by spiral block"
    if sampler != "independent":
        return f"the {sampler} sampler seeds by pixel and permutation (only independent is reproduced)"
    return None


def sampler_class() -> type:
    """Mitsuba's ``independent`` sampler, for the current variant, seeded by global sample index.

    ``seed(seed, n)`` seeds lane ``i`` with PCG32 ``seed(v0, v1)``,
    ``(v0, v1) = sample_tea_32(base_seed + seed, offset + i)`` (``PCG32Sampler::seed`` with the
    lane index moved by ``offset``); ``next_1d`` is PCG32's ``next_float32``. With ``offset`` 0 it
    draws the built-in sampler's numbers bit for bit (``tests/test_tiles.py``).
    """
    variant = mi.variant()
    if variant not in _CLASSES:

        class GlobalIndexSampler(mi.Sampler):
            DRJIT_STRUCT = {"rng": mi.PCG32}  # the PCG32 state is loop state in the integrators

            def __init__(self, props, base_seed: int = 0, offset: int = 0):
                super().__init__(props)
                self.base_seed = int(base_seed)
                self.offset = int(offset)
                self.rng = mi.PCG32()

            def seed(self, seed, wavefront_size=0xFFFFFFFF):
                lane = dr.arange(mi.UInt32, int(wavefront_size)) + dr.opaque(mi.UInt32, self.offset)
                value = dr.opaque(mi.UInt32, (self.base_seed + int(seed)) % 2**32)
                v0, v1 = mi.sample_tea_32(value, lane)
                self.rng = mi.PCG32()
                self.rng.seed(v0, v1)  # not PCG32(n, v0, v1): that adds arange(n) to both

            def next_1d(self, active=True):
                return self.rng.next_float32(active)

            def next_2d(self, active=True):
                first = self.rng.next_float32(active)
                return mi.Point2f(first, self.rng.next_float32(active))

            def schedule_state(self):
                dr.schedule(self.rng.state, self.rng.inc)

            def to_string(self):
                return f"GlobalIndexSampler[base_seed={self.base_seed}, offset={self.offset}]"

        _CLASSES[variant] = GlobalIndexSampler
    return _CLASSES[variant]


def dict_base_seed(scene_dict: dict) -> int | None:
    """The sampler's own ``seed`` in a Mitsuba scene dictionary (Mitsuba's default 0 where the
    sensor's sampler gives none), or None where the dictionary does not say (no sensor dict, or
    a sampler given as an object)."""
    sensor = scene_dict.get("sensor")
    if not isinstance(sensor, dict):
        return None
    sampler = sensor.get("sampler", {})
    if not isinstance(sampler, dict):
        return None
    return int(sampler.get("seed", 0))


#: How Mitsuba 3.9's ``IndependentSampler::to_string`` writes the sampler's base seed: the only
#: place a loaded sampler shows it (``mi.traverse`` exposes no parameter of a sampler, and the
#: Python bindings have no accessor).
_BASE_SEED_TEXT = re.compile(r"^\s*base_seed = (\d+)\s*$", re.MULTILINE)


def _base_seed(sampler, known: int | None = None) -> int:
    """The base seed Mitsuba adds to ``mi.render``'s ``seed`` (``PCG32Sampler::seed``).

    ``known`` is the seed the scene dictionary gave the sampler (:func:`dict_base_seed`); it is
    checked against the loaded sampler's description where that shows one. Without ``known``,
    the description must show it: a Mitsuba whose text differs is a ValueError saying so, never a
    band drawn with a wrong seed."""
    if sampler.class_name() != "IndependentSampler":
        raise ValueError(f"render_rows needs the independent sampler, not {sampler.class_name()}")
    found = _BASE_SEED_TEXT.findall(str(sampler))
    shown = int(found[0]) if len(found) == 1 else None
    if known is not None:
        if shown is not None and shown != int(known):
            raise ValueError(
                f"render_rows: the scene dictionary seeds the sampler with {known} but the loaded "
                f"sampler's base seed is {shown} (a scene loaded from another dictionary?)"
            )
        return int(known)
    if shown is None:
        raise ValueError(
            f"render_rows: cannot read the sampler's base seed: Mitsuba {mi.__version__}'s "
            f"description of it has no single 'base_seed = N' line (written for Mitsuba 3.9); "
            "pass base_seed (the scene dictionary's sampler seed) to render_rows"
        )
    return shown


def render_rows(
    scene, spp: int, seed: int, first_row: int, rows: int, *, base_seed: int | None = None
) -> np.ndarray:
    """Rows ``[first_row, first_row + rows)`` of ``mi.render(scene, spp=spp, seed=seed)``.

    Parameters
    ----------
    scene : mitsuba.Scene
        A loaded scene with one sensor, an uncropped film, the independent sampler and a C++
        sampling integrator, in a JIT variant.
    spp, seed : int
        Samples per pixel and seed of this pass, as given to ``mi.render``.
    first_row, rows : int
        The band of rows.
    base_seed : int, optional
        The ``seed`` the scene dictionary gave the sampler (:func:`dict_base_seed`), which Mitsuba
        adds to ``seed``. Mitsuba shows a loaded sampler's base seed only in its text
        description; given here, it is used (and checked against that text where it can be read),
        so a Mitsuba that formats the text differently still renders the right band. Not given,
        the text must show it (ValueError otherwise).

    Returns
    -------
    numpy.ndarray
        rows × W × channels, float32: the film's developed rows, equal bit for bit to the same
        rows of the whole film's render.
    """
    if not dr.is_jit_v(mi.Float):
        raise ValueError("render_rows needs a JIT variant (llvm_* or cuda_*)")
    sensor = scene.sensors()[0]
    film, integrator = sensor.film(), scene.integrator()
    if film.sample_border():
        raise ValueError("render_rows does not handle a film with sample_border")
    w, h = (int(v) for v in film.crop_size())
    if tuple(int(v) for v in film.crop_offset()) != (0, 0) or (w, h) != tuple(int(v) for v in film.size()):
        raise ValueError("render_rows needs the uncropped film")
    spp = int(spp)
    rfilter = film.rfilter()
    box = rfilter.is_box_filter()
    # A wider filter splats samples into the neighbouring rows: trace those rows' samples too.
    margin = 0 if box else int(np.ceil(rfilter.radius())) + 1
    lo, hi = max(0, int(first_row) - margin), min(h, int(first_row) + int(rows) + margin)
    start = lo * w * spp
    pad = start % ALIGN_LANES
    n = (hi - lo) * w * spp + pad

    sampler = sampler_class()(mi.Properties(), _base_seed(sensor.sampler(), base_seed), start - pad)
    sampler.set_sample_count(spp)
    sampler.set_samples_per_wavefront(spp)
    sampler.seed(seed, n)
    n_channels = film.prepare(integrator.aov_names())
    # The whole film's block: a block of the band's rows alone would compile its offset and size
    # into the kernel, a new kernel for every band layout (measured: 8 compiled for a 5-band render
    # after a 7-band one, 0 with the whole block).
    block = film.create_block()
    block.set_offset(film.crop_offset())
    block.set_coalesce(block.coalesce() and spp >= 4)

    # The sample's pixel, from its global index (render(): idx / spp, then row and column).
    lane = dr.arange(mi.UInt32, n)
    active = lane >= dr.opaque(mi.UInt32, pad)
    idx = lane + dr.opaque(mi.UInt32, start - pad)
    log_spp = spp.bit_length() - 1
    if 1 << log_spp == spp:
        idx = idx >> dr.opaque(mi.UInt32, log_spp)
    else:
        idx = idx // dr.opaque(mi.UInt32, spp)
    py = idx // w
    px = idx - py * w
    pos = mi.Vector2f(mi.Vector2u(px, py))

    # render_sample(), in its order of sampler draws.
    scale = 1.0 / mi.ScalarVector2f(w, h)
    offset = -mi.ScalarVector2f(film.crop_offset()) * scale
    sample_pos = pos + sampler.next_2d(active)
    adjusted_pos = dr.fma(sample_pos, scale, offset)
    aperture_sample = mi.Point2f(0.5)
    if sensor.needs_aperture_sample():
        aperture_sample = sampler.next_2d(active)
    t = mi.Float(sensor.shutter_open())
    if sensor.shutter_open_time() > 0.0:
        t = t + sampler.next_1d(active) * sensor.shutter_open_time()
    wavelength_sample = mi.Float(0.0)
    if mi.is_spectral:
        wavelength_sample = sampler.next_1d(active)
    ray, ray_weight = sensor.sample_ray_differential(t, wavelength_sample, adjusted_pos, aperture_sample)
    if ray.has_differentials:
        ray.scale_differential(float(np.float32(1.0) / np.sqrt(np.float32(spp))))
    spec, valid, aovs = integrator.sample(scene, sampler, ray, None, active)
    spec_u = mi.unpolarized_spectrum(ray_weight * spec)
    alpha = dr.select(valid, mi.Float(1.0), mi.Float(0.0))
    if mi.has_flag(film.flags(), mi.FilmFlags.Special):
        values = film.prepare_sample(spec_u, ray.wavelengths, n_channels, 1.0, alpha, valid)
    else:
        if mi.is_spectral:
            rgb = mi.spectrum_to_srgb(spec_u, ray.wavelengths, active)
        elif mi.is_monochromatic:
            rgb = mi.Color3f(spec_u.x)
        else:
            rgb = spec_u
        head = [rgb.x, rgb.y, rgb.z]
        head += [alpha, mi.Float(1.0)] if mi.has_flag(film.flags(), mi.FilmFlags.Alpha) else [mi.Float(1.0)]
        values = head + list(aovs)
    # Mitsuba puts a box-filtered sample at its pixel, not at pixel + ξ ("numerical instabilities").
    block.put(pos if box else sample_pos, values, active)
    film.put_block(block)
    image = np.array(film.develop(), dtype=np.float32)
    return image[int(first_row) : int(first_row) + int(rows)]
