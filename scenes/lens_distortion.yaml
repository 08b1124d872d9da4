# Lens distortion (OpenCV's Brown–Conrady model): a checkerboard wall and a grid of thin emissive
# lines seen through barrel distortion (k1 < 0). Straight lines bow outward toward the frame's
# edges; `--set camera.distortion.k1=0.2` gives pincushion. `lenssim info` prints where each object
# lands (CameraGeometry.project, the same model as cv2.projectPoints).
name: lens_distortion
render: {spp: 32, seed: 0, integrator: direct}
camera:
  model: pinhole
  sensor: {width_mm: 6.4, resolution: [480, 320]}
  intrinsics: {fx: 400.0, fy: 400.0, cx: 239.5, cy: 159.5}
  distortion: {k1: -0.28, k2: 0.07, p1: 0.0, p2: 0.0, k3: 0.0}
  pose: {position: [0, 0, 0], look_at: [0, 0, 1], up: [0, -1, 0]}
  radiometry: irradiance
objects:
  - {type: rectangle, center: [0, 0, 2.0], size: [4.0, 3.0], normal: [0, 0, -1],
     reflectance: {checkerboard: {squares: [16, 12], colors: [0.85, 0.15]}}}
  - {type: rectangle, center: [0, -0.75, 1.99], size: [4.0, 0.012], normal: [0, 0, -1], emission: [4, 0.5, 0.5]}
  - {type: rectangle, center: [0, 0.75, 1.99], size: [4.0, 0.012], normal: [0, 0, -1], emission: [4, 0.5, 0.5]}
  - {type: rectangle, center: [-1.2, 0, 1.99], size: [0.012, 3.0], normal: [0, 0, -1], emission: [0.5, 0.5, 4]}
  - {type: rectangle, center: [1.2, 0, 1.99], size: [0.012, 3.0], normal: [0, 0, -1], emission: [0.5, 0.5, 4]}
lights:
  - {type: constant, radiance: 1.0}
