# Homography: a planar target (0.8 x 0.6 m, smooth colour blobs inside a white frame) seen from
# 43 deg off its normal. Its four corners (fitted edges, intersected) in this view and in a
# fronto-parallel view give H by the normalised DLT; warping this view by H rectifies it, and
# the result matches the fronto-parallel render (tests/physics/test_homography.py; the
# fronto-parallel view is --set 'camera.pose={position: [0, 0, -1.0], look_at: [0, 0, 0]}').
# A directional light along the normal makes both views the same radiance, rho * E / pi, and
# noise-free up to antialiasing. docs/calibration.md.
name: homography
render: {spp: 16, seed: 0, integrator: direct, sampler: stratified}
camera:
  model: pinhole
  sensor: {width_mm: 6.4, resolution: [640, 480]}
  intrinsics: {fx: 600.0, fy: 600.0, cx: 319.5, cy: 239.5}
  pose: {position: [0.62, -0.3, -0.75], look_at: [0, 0, 0], up: [0.1, -1, 0]}
  radiometry: radiance
objects:
  - {type: rectangle, center: [0, 0, 0], size: [0.8, 0.6], normal: [0, 0, -1],
     reflectance: {image: textures/homography_target.png}}
lights:
  - {type: directional, direction: [0, 0, 1], irradiance: 3.14159265}
