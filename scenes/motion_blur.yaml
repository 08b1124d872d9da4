# Motion blur with a global shutter (1/30 s): the camera pans at 30 deg/s and drifts sideways at
# 1 m/s while a red ball crosses the view at 4 m/s the other way. The pan smears everything by
# fx*(tan(theta0) - tan(theta0 - w*T)) (5.6 px at the centre, fx = 320 px); the drift adds
# parallax, fx*v*T/Z: 7.1 px for the near lamps (1.5 m), 2.7 px for the far ones (4 m); the ball
# (2.5 m) streaks a further fx*5 m/s*T/Z = 21 px.
# Camera motion needs no slices (each ray moves the camera to its own time); the ball is rendered
# in time slices (auto: steps below half a pixel). Compare --set camera.shutter.type=rolling
# --set camera.shutter.readout_s=0.03, or camera.exposure_s=0.002 for a sharp frame.
name: motion_blur
render: {spp: 16, seed: 0, integrator: direct}
camera:
  model: pinhole
  sensor: {width_mm: 24.0, resolution: [320, 213]}
  focal_length_mm: 24.0
  exposure_s: 0.0333
  pose: {position: [0, 0, 0], look_at: [0, 0, 1], up: [0, -1, 0]}
  motion: {angular_velocity_deg_s: [0, 30.0, 0], velocity_m_s: [1.0, 0, 0]}
objects:
  - {type: rectangle, center: [0, 0, 4.2], size: [8, 6], normal: [0, 0, -1],
     reflectance: {checkerboard: {squares: [16, 12], colors: [0.8, 0.2]}}}
  - {type: sphere, center: [-0.6, -0.45, 1.5], radius: 0.02, emission: 10.0}
  - {type: sphere, center: [-0.3, -0.45, 1.5], radius: 0.02, emission: 10.0}
  - {type: sphere, center: [0.9, -0.9, 4.0], radius: 0.04, emission: 10.0}
  - {type: sphere, center: [1.3, -0.9, 4.0], radius: 0.04, emission: 10.0}
  - {type: sphere, center: [0.1, 0.25, 2.5], radius: 0.15, reflectance: [0.8, 0.15, 0.1],
     motion: {velocity_m_s: [-4.0, 0, 0]}}
lights:
  - {type: constant, radiance: 0.4}
  - {type: directional, direction: [0.3, 0.6, 1.0], irradiance: 2.0}
