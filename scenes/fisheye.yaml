# Fisheye (OpenCV's equidistant model, θ_d = θ(1 + k1θ² + …)): a 180° view up from the floor of
# a checkerboard room. The image circle is r = fx·θ_d(90°); beyond it no light arrives. In
# irradiance mode the falloff is cos θ·sin θ/(θ_d·θ_d'), see docs/physics.md (Fisheye).
name: fisheye
render: {spp: 32, seed: 0, integrator: path, max_depth: 3}
camera:
  model: fisheye
  sensor: {width_mm: 6.4, resolution: [384, 384]}
  intrinsics: {fx: 118.0, fy: 118.0, cx: 191.5, cy: 191.5}
  fisheye: {k1: 0.02, k2: -0.004, k3: 0.0, k4: 0.0}
  pose: {position: [0, 0.2, -1.2], look_at: [0, 0.2, 1.0], up: [0, -1, 0]}
objects:  # a 4 × 2 × 4 m room of checkerboard walls facing inward (world −y is up)
  - {type: rectangle, center: [0, 1, 0], size: [4, 4], normal: [0, -1, 0],
     reflectance: {checkerboard: {squares: [8, 8], colors: [0.8, 0.2]}}}
  - {type: rectangle, center: [0, -1, 0], size: [4, 4], normal: [0, 1, 0], reflectance: 0.6}
  - {type: rectangle, center: [2, 0, 0], size: [4, 2], normal: [-1, 0, 0],
     reflectance: {checkerboard: {squares: [8, 4], colors: [0.7, 0.3]}}}
  - {type: rectangle, center: [-2, 0, 0], size: [4, 2], normal: [1, 0, 0],
     reflectance: {checkerboard: {squares: [8, 4], colors: [0.7, 0.3]}}}
  - {type: rectangle, center: [0, 0, 2], size: [4, 2], normal: [0, 0, -1],
     reflectance: {checkerboard: {squares: [8, 4], colors: [0.7, 0.3]}}}
  - {type: rectangle, center: [0, 0, -2], size: [4, 2], normal: [0, 0, 1], reflectance: 0.5}
  - {type: sphere, center: [0.8, 0.6, 0.6], radius: 0.2, reflectance: [0.8, 0.2, 0.2]}
  - {type: sphere, center: [-0.9, 0.4, 0.9], radius: 0.25, reflectance: [0.2, 0.7, 0.3]}
  - {type: disk, center: [0, -0.99, 0], radius: 0.4, normal: [0, 1, 0], emission: 25.0}
