# A real lens: the Double Gauss 50 mm f/2 (lenssim/lenses/double_gauss_50mm.zmx) traced ray by ray,
# focused at 2 m. Depth of field from a real lens, and at the frame's edge the cat's-eye bokeh of
# the out-of-focus highlights (the lens's own barrel vignettes the oblique beams at full aperture;
# --set camera.f_number=5.6 makes them round). `lenssim info` prints the lens's first-order data.
name: double_gauss
render: {spp: 32, seed: 0, integrator: path, max_depth: 4}
camera:
  model: lens_system
  lens: {file: double_gauss_50mm}
  focus_distance_m: 2.0
  sensor: {width_mm: 36.0, resolution: [480, 320]}
  pose: {position: [0, -0.35, 0], look_at: [0, -0.1, 2.0], up: [0, -1, 0]}
objects:
  - {type: rectangle, center: [0, 0.2, 3.0], size: [6, 8], normal: [0, -1, 0],
     reflectance: {checkerboard: {squares: [24, 32], colors: [0.8, 0.1]}}}
  - {type: sphere, name: near, center: [-0.3, 0.05, 1.3], radius: 0.15, reflectance: [0.8, 0.2, 0.2]}
  - {type: sphere, name: focus, center: [0.0, 0.05, 2.0], radius: 0.15, reflectance: [0.2, 0.8, 0.2]}
  - {type: sphere, name: far, center: [0.6, 0.05, 4.0], radius: 0.15, reflectance: [0.2, 0.3, 0.9]}
  - {type: sphere, name: light_edge, center: [-2.05, -1.05, 7.0], radius: 0.03, emission: 400.0}
  - {type: sphere, name: light_edge2, center: [2.0, -0.95, 7.0], radius: 0.03, emission: 400.0}
  - {type: sphere, name: light_centre, center: [0.3, -0.65, 7.0], radius: 0.03, emission: 400.0}
lights:
  - {type: constant, radiance: 0.6}
  - {type: directional, direction: [-0.3, 1.0, 0.6], irradiance: 3.0}
