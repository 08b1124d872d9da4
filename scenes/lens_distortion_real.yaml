# Distortion that comes from the optics: a 22 mm wide-angle lens (lenssim/lenses/wide_angle_22mm.dat,
# traced ray by ray) at f/8 looking square-on at a grid. Straight lines bow toward the frame's
# edge (barrel distortion, about −1 % at 30°), as rayoptics' real chief ray predicts
# (tests/physics/test_lens_system.py::test_wide_angle_distortion_matches_rayoptics_chief_ray);
# `lenssim info` gives the paraxial K, which the render departs from at the edges.
name: lens_distortion_real
render: {spp: 32, seed: 0, integrator: direct}
camera:
  model: lens_system
  lens: {file: wide_angle_22mm}
  f_number: 8.0
  focus_distance_m: 1.0
  sensor: {width_mm: 36.0, resolution: [480, 320]}
  pose: {position: [0, 0, 0], look_at: [0, 0, 1], up: [0, -1, 0]}
objects:
  - {type: rectangle, center: [0, 0, 1.0], size: [2.4, 1.6], normal: [0, 0, -1],
     reflectance: {checkerboard: {squares: [24, 16], colors: [0.85, 0.05]}}}
lights:
  - {type: constant, radiance: 1.0}
