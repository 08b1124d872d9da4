"""The sensor pipeline after the optics: pure numpy on arrays, no mitsuba or drjit.

The modules follow the data (docs/contributing.md):

- :mod:`~lenssim.pipeline.electrons` — irradiance × exposure × pixel area × λ/(hc) × QE → electrons
- :mod:`~lenssim.pipeline.cfa` — Bayer patterns, masks, mosaicking, the filter-colour view
- :mod:`~lenssim.pipeline.noise` — EMVA 1288 linear model: shot, dark, read noise, gain, ADC
- :mod:`~lenssim.pipeline.demosaic` — bilinear, Malvar 2004, Menon 2007; CPSNR
- :mod:`~lenssim.pipeline.white_balance` — gains from the illuminant or grey world
- :mod:`~lenssim.pipeline.spectra` — camera sensitivities (datasets, CSV), illuminants, camera RGB
  of spectra, white points, ColorChecker references, ΔE2000
- :mod:`~lenssim.pipeline.colour_correction` — the ColorChecker 3×3 fit and the one XYZ → sRGB
  path (Bradford adaptation to D65)
- :mod:`~lenssim.pipeline.chain` — the whole chain on a render: exposure (or auto exposure),
  saturation report, processing

Submodules are imported explicitly (``from lenssim.pipeline import noise``) so that importing
the package does not pull in colour-science until it is needed.
"""
