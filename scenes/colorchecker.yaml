# ColorChecker through the whole sensor chain, in spectral rendering. The 24 patches carry
# colour-science's measured spectral reflectances ("ColorChecker N Ohta"), lit by D65 daylight
# through a window: a sky (constant environment) and a sun (directional light), both with the D65
# spectrum, about 500 lux on the chart. The film records the Nikon 5100's measured RGB
# sensitivities (NPL) as photoelectrons; then an RGGB mosaic, EMVA 1288 noise (100 000 e⁻ wells
# of 10 µm pixels, 3 e⁻ read noise), a 14-bit ADC, white balance for D65 on the mosaic, Menon 2007
# demosaicing and the 3 × 3 ColorChecker matrix fitted for this camera (white-point preserving, Finlayson 1997)
# take it to XYZ, adapted (Bradford) from the white-balance illuminant to sRGB's D65.
# At 1/60 s and f/2.8 the white patch collects ≈ 45 000 e⁻ in green (45 % of the well) and no
# pixel saturates. A white and a grey ball (the white 9.5 and neutral 5 reflectances) show the
# sun's shading; the wall 1.5 m beyond focus is slightly blurred (≈ 3 px blur circle). The 16 mm
# lens on the 7.68 mm sensor has the field of a 50 mm lens on the D5100's APS-C sensor.
# The colour grain is mostly the Monte Carlo noise of the spectral render (32 spp).
# Compare `--set pipeline.color_correction=none` (camera RGB shown as sRGB: desaturated),
# `--set pipeline.white_balance=none` (green cast: the raw response to D65), or
# `--set "camera.sensor.sensitivities=Sigma SDMerill (NPL)"` (strongly overlapping curves: the
# fitted matrix amplifies the noise many times). raw.png shows the Bayer mosaic.
# tests/physics/test_colorchecker.py measures the chart's ΔE2000 against CIE colorimetry.
name: colorchecker
render: {spp: 32, seed: 0, integrator: path, max_depth: 3, variant: spectral}
camera:
  model: thin_lens
  exposure_s: 0.0167
  sensor:
    width_mm: 7.68             # 10 µm pixels
    resolution: [768, 512]
    cfa: RGGB
    sensitivities: Nikon 5100 (NPL)
    quantum_efficiency: 0.6
    full_well_e: 100000
    read_noise_e: 3.0
    dark_current_e_per_s: 1.0
    gain_dn_per_e: 0.16        # the full well fits the 14-bit ADC
    adc_bits: 14
    black_level_dn: 64
    noise: true
  focal_length_mm: 16.0
  f_number: 2.8
  focus_distance_m: 1.5
  pose: {position: [0, -0.12, 0], look_at: [0, 0.0, 1.5], up: [0, -1, 0]}
objects:
  # The chart: a black board leaning back 10°, patches 1 mm in front of it, 40 mm on a 46 mm grid.
  - {type: rectangle, name: board, center: [0, 0, 1.5], size: [0.29, 0.2],
     normal: [0, -0.1736, -0.9848], reflectance: 0.04}
  - {type: rectangle, center: [-0.115, -0.0681, 1.511], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: dark skin}}
  - {type: rectangle, center: [-0.069, -0.0681, 1.511], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: light skin}}
  - {type: rectangle, center: [-0.023, -0.0681, 1.511], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: blue sky}}
  - {type: rectangle, center: [0.023, -0.0681, 1.511], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: foliage}}
  - {type: rectangle, center: [0.069, -0.0681, 1.511], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: blue flower}}
  - {type: rectangle, center: [0.115, -0.0681, 1.511], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: bluish green}}
  - {type: rectangle, center: [-0.115, -0.0228, 1.503], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: orange}}
  - {type: rectangle, center: [-0.069, -0.0228, 1.503], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: purplish blue}}
  - {type: rectangle, center: [-0.023, -0.0228, 1.503], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: moderate red}}
  - {type: rectangle, center: [0.023, -0.0228, 1.503], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: purple}}
  - {type: rectangle, center: [0.069, -0.0228, 1.503], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: yellow green}}
  - {type: rectangle, center: [0.115, -0.0228, 1.503], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: orange yellow}}
  - {type: rectangle, center: [-0.115, 0.0225, 1.495], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: blue}}
  - {type: rectangle, center: [-0.069, 0.0225, 1.495], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: green}}
  - {type: rectangle, center: [-0.023, 0.0225, 1.495], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: red}}
  - {type: rectangle, center: [0.023, 0.0225, 1.495], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: yellow}}
  - {type: rectangle, center: [0.069, 0.0225, 1.495], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: magenta}}
  - {type: rectangle, center: [0.115, 0.0225, 1.495], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: cyan}}
  - {type: rectangle, center: [-0.115, 0.0678, 1.487], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: white 9.5 (.05 D)}}
  - {type: rectangle, center: [-0.069, 0.0678, 1.487], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: neutral 8 (.23 D)}}
  - {type: rectangle, center: [-0.023, 0.0678, 1.487], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: neutral 6.5 (.44 D)}}
  - {type: rectangle, center: [0.023, 0.0678, 1.487], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: neutral 5 (.70 D)}}
  - {type: rectangle, center: [0.069, 0.0678, 1.487], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: neutral 3.5 (1.05 D)}}
  - {type: rectangle, center: [0.115, 0.0678, 1.487], size: [0.04, 0.04], normal: [0, -0.1736, -0.9848], reflectance: {colorchecker: black 2 (1.5 D)}}
  # A table, two balls on it, and a wall of two greys beyond focus.
  - {type: rectangle, name: table, center: [0, 0.0985, 2.0], size: [3.0, 4.0], normal: [0, -1, 0],
     reflectance: [0.45, 0.36, 0.27]}
  - {type: sphere, name: white_ball, center: [-0.22, 0.0485, 1.42], radius: 0.05,
     reflectance: {colorchecker: white 9.5 (.05 D)}}
  - {type: sphere, name: grey_ball, center: [0.22, 0.0485, 1.42], radius: 0.05,
     reflectance: {colorchecker: neutral 5 (.70 D)}}
  - {type: rectangle, name: wall, center: [0, -0.5, 3.0], size: [4.0, 2.0], normal: [0, 0, -1],
     reflectance: {checkerboard: {squares: [20, 10], colors: [0.55, 0.35]}}}
lights:
  - {type: constant, radiance: {illuminant: D65, scale: 0.001}}
  - {type: directional, direction: [0.45, 0.6, 0.66], irradiance: {illuminant: D65, scale: 0.006}}
pipeline:
  demosaic: menon2007
  white_balance: {method: illuminant, illuminant: D65}
  color_correction: colorchecker
  output: srgb
