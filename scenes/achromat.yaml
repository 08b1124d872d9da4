# An achromatic doublet (crown + flint, lenssim/lenses/achromat_100mm.zmx, f = 100 mm) at f/4,
# rendered spectrally: its two glasses bring F and C light to one focus (φ₁/V₁ + φ₂/V₂ = 0), so
# the checkerboard's white edges stay neutral. Compare the singlet:
#   lenssim render scenes/achromat.yaml --set camera.lens.file=plano_convex_50mm
# (f = 50 mm, the same glass as the doublet's crown: colour fringes at every edge).
name: achromat
render: {spp: 32, seed: 0, integrator: direct, variant: spectral}
camera:
  model: lens_system
  lens: {file: achromat_100mm}
  f_number: 4.0
  focus_distance_m: 3.0
  sensor: {width_mm: 24.0, resolution: [360, 240]}
  pose: {position: [0, 0, 0], look_at: [0, 0, 1], up: [0, -1, 0]}
objects:
  - {type: rectangle, center: [0, 0, 3.0], size: [2.0, 1.4], normal: [0, 0, -1],
     reflectance: {checkerboard: {squares: [20, 14], colors: [0.9, 0.02]}}}
lights:
  - {type: constant, radiance: 1.0}
