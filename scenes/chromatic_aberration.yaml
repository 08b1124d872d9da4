# Longitudinal and lateral colour of a real singlet, rendered spectrally: the f = 50 mm N-BK7
# plano-convex lens at f/4, focused at 3 m. Each camera ray carries one wavelength (the others'
# weights zeroed, the first's multiplied by their number), so the glass's dispersion
# (n_F − n_C = 0.0081) separates the colours: blue focuses about 0.8 mm short of red
# (f_F − f_C ≈ −f/V_d), and white edges near the frame's edge grow coloured fringes.
name: chromatic_aberration
render: {spp: 32, seed: 0, integrator: direct, variant: spectral}
camera:
  model: lens_system
  lens: {file: plano_convex_50mm}
  f_number: 4.0
  focus_distance_m: 3.0
  sensor: {width_mm: 24.0, resolution: [360, 240]}
  pose: {position: [0, 0, 0], look_at: [0, 0, 1], up: [0, -1, 0]}
objects:
  - {type: rectangle, center: [0, 0, 3.0], size: [2.0, 1.4], normal: [0, 0, -1],
     reflectance: {checkerboard: {squares: [10, 7], colors: [0.9, 0.02]}}}
lights:
  - {type: constant, radiance: 1.0}
