# Calibration round trip (Zhang's method): `lenssim calibrate scenes/calibration_checkerboard.yaml`
# renders 16 seeded views of this checkerboard (tilts 15-45 deg from the board normal, distances
# where the board spans 45-80 % of the image width), detects the 8 x 6 inner corners with OpenCV,
# runs cv2.calibrateCamera (k1, k2, p1, p2; k3 fixed at 0) and writes calibration.json (estimated vs true K and distortion,
# per-view reprojection errors) and corners.png. `lenssim render` shows the pose below.
# The board: 9 x 7 squares of 40 mm on a 0.36 x 0.28 m rectangle centred at the origin, facing -z;
# its inner corner (i, j) sits at (-0.18 + 0.04 i, -0.14 + 0.04 j) along (width = +x,
# height = normal x width = -y) (docs/calibration.md). A directional light makes every view
# noise-free up to antialiasing (radiance = reflectance x irradiance / pi).
name: calibration_checkerboard
render: {spp: 16, seed: 0, integrator: direct, sampler: stratified}
camera:
  model: pinhole
  sensor: {width_mm: 6.4, resolution: [640, 480]}
  intrinsics: {fx: 600.0, fy: 600.0, cx: 324.0, cy: 236.5}
  distortion: {k1: -0.15}   # barrel; calibrateCamera estimates k1, k2, p1, p2
  pose: {position: [0.15, -0.1, -0.7], look_at: [0, 0, 0], up: [0, -1, 0]}
  radiometry: radiance
objects:
  - {type: rectangle, center: [0, 0, 0], size: [0.36, 0.28], normal: [0, 0, -1],
     reflectance: {checkerboard: {squares: [9, 7], colors: [0.8, 0.05]}}}
lights:
  - {type: directional, direction: [0, 0, 1], irradiance: 3.14159265}
