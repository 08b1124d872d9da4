# Reciprocity of shutter speed and f-number: f/2.8 at 1/500 s here; compare
# --set camera.f_number=11 --set camera.exposure_s=0.0333 (the lectures' pair). The signal is
# E·T with E = pi L sin^2(alpha) on axis: the exact ratio of the two exposures is 0.900
# (lenssim.optics.analytic.reciprocity_ratio; T/N^2 alone says 0.926), and the blur differs:
# the ball (3 m/s at the focus distance, 7 px across) streaks 2 px at 1/500 s and 34 px at 1/30 s; the
# card at 2 m is sharper at f/11. meta.json -> time records the exposure interval and slices.
name: shutter_aperture_reciprocity
render: {spp: 16, seed: 0, integrator: direct}
camera:
  model: thin_lens
  sensor: {width_mm: 7.2, resolution: [240, 160], cfa: RGGB, noise: true}
  focal_length_mm: 50.0
  f_number: 2.8
  focus_distance_m: 5.0
  exposure_s: 0.002
objects:
  - {type: rectangle, center: [0, 0, 5.5], size: [2, 2], normal: [0, 0, -1], emission: 0.01}
  - {type: sphere, center: [0.05, 0.0, 5.0], radius: 0.01, emission: 0.03,
     motion: {velocity_m_s: [-3.0, 0, 0]}}
  - {type: rectangle, center: [0.1, 0.07, 2.0], size: [0.04, 0.04], normal: [0, 0, -1],
     emission: [0.04, 0.008, 0.004]}
pipeline: {demosaic: malvar2004, white_balance: none, color_correction: none}
