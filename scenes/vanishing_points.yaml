# Vanishing points and the horizon: three families of parallel 3D lines seen by a pinhole camera
# 1.5 m above the ground, turned 45 deg about the vertical and looking 35 deg down.
# Rails along world +z and along world +x lie on the ground (y = 1.5; world y points down, as in
# the camera of the identity pose); posts stand along world y. Each family's images meet at
# v = K R d (d = (0,0,1), (1,0,0), (0,1,0)): about (2, 57), (637, 57) and (319.5, 611) px here,
# and the two ground families' vanishing points span the horizon l = K^-T R n, n = (0, -1, 0).
# Measured in tests/physics/test_vanishing_points.py (docs/calibration.md). Each line is a 3 cm
# wide emissive strip; the objects' names say which family it belongs to.
name: vanishing_points
render: {spp: 16, seed: 0, integrator: direct, sampler: stratified}
camera:
  model: pinhole
  sensor: {width_mm: 6.4, resolution: [640, 480]}
  intrinsics: {fx: 260.0, fy: 260.0, cx: 319.5, cy: 239.5}
  pose: {position: [0, 0, 0], look_at: [0.579228, 0.573576, 0.579228], up: [0, -1, 0]}
  radiometry: radiance
objects:
  - {name: z-rail, type: rectangle, center: [-0.3, 1.5, 2.55], size: [0.03, 3.3], normal: [0, -1, 0], emission: 1.0}
  - {name: z-rail, type: rectangle, center: [0.3, 1.5, 2.55], size: [0.03, 3.3], normal: [0, -1, 0], emission: 1.0}
  - {name: z-rail, type: rectangle, center: [0.9, 1.5, 2.55], size: [0.03, 3.3], normal: [0, -1, 0], emission: 1.0}
  - {name: z-rail, type: rectangle, center: [1.5, 1.5, 2.55], size: [0.03, 3.3], normal: [0, -1, 0], emission: 1.0}
  - {name: x-rail, type: rectangle, center: [2.55, 1.5, -0.3], size: [3.3, 0.03], normal: [0, -1, 0], emission: 1.0}
  - {name: x-rail, type: rectangle, center: [2.55, 1.5, 0.3], size: [3.3, 0.03], normal: [0, -1, 0], emission: 1.0}
  - {name: x-rail, type: rectangle, center: [2.55, 1.5, 0.9], size: [3.3, 0.03], normal: [0, -1, 0], emission: 1.0}
  - {name: x-rail, type: rectangle, center: [2.55, 1.5, 1.5], size: [3.3, 0.03], normal: [0, -1, 0], emission: 1.0}
  - {name: post, type: rectangle, center: [1.3, 0.8, 1.3], size: [0.03, 1.4], normal: [-0.707107, 0.0, -0.707107], emission: 1.0}
  - {name: post, type: rectangle, center: [0.9, 0.8, 2.2], size: [0.03, 1.4], normal: [-0.378633, 0.0, -0.925547], emission: 1.0}
  - {name: post, type: rectangle, center: [2.2, 0.8, 0.9], size: [0.03, 1.4], normal: [-0.925547, 0.0, -0.378633], emission: 1.0}
  - {name: post, type: rectangle, center: [2.5, 0.8, 1.7], size: [0.03, 1.4], normal: [-0.826927, 0.0, -0.56231], emission: 1.0}
  - {name: post, type: rectangle, center: [1.7, 0.8, 2.5], size: [0.03, 1.4], normal: [-0.56231, 0.0, -0.826927], emission: 1.0}
