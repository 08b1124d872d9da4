# Orthographic projection: a row of equal cubes and two rails receding in depth keep their size
# and stay parallel (u = cx + X·W/view_width_m, depth plays no part). For the perspective view of
# the same scene, where the rails converge and far cubes shrink:
#   lenssim render scenes/orthographic_vs_perspective.yaml --set camera.model=pinhole \
#     --set camera.view_width_m=null --set camera.focal_length_mm=4.0
name: orthographic_vs_perspective
render: {spp: 32, seed: 0, integrator: direct}
camera:
  model: orthographic
  sensor: {width_mm: 6.4, resolution: [480, 320]}
  view_width_m: 6.0
  pose: {position: [1.5, -1.5, -1.0], look_at: [0, 0.3, 4.0], up: [0, -1, 0]}
  radiometry: irradiance
objects:
  - {type: rectangle, center: [0, 0.5, 4.0], size: [8, 12], normal: [0, -1, 0],
     reflectance: {checkerboard: {squares: [16, 24], colors: [0.7, 0.3]}}}
  - {type: cube, center: [-0.8, 0.3, 1.5], size: [0.4, 0.4, 0.4], reflectance: [0.8, 0.2, 0.2]}
  - {type: cube, center: [-0.8, 0.3, 3.5], size: [0.4, 0.4, 0.4], reflectance: [0.8, 0.2, 0.2]}
  - {type: cube, center: [-0.8, 0.3, 5.5], size: [0.4, 0.4, 0.4], reflectance: [0.8, 0.2, 0.2]}
  - {type: cube, center: [-0.8, 0.3, 7.5], size: [0.4, 0.4, 0.4], reflectance: [0.8, 0.2, 0.2]}
  - {type: cube, center: [0.3, 0.47, 5.0], size: [0.05, 0.05, 8.0], emission: [3, 3, 0.5]}
  - {type: cube, center: [0.9, 0.47, 5.0], size: [0.05, 0.05, 8.0], emission: [3, 3, 0.5]}
lights:
  - {type: constant, radiance: 0.5}
  - {type: directional, direction: [-0.3, 1.0, 0.6], irradiance: 2.0}
