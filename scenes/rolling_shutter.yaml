# Rolling shutter: a three-blade propeller turning 1.5 times while the sensor reads its rows
# top to bottom in 1/30 s, each row exposed for 1/4000 s. Row v sees the propeller at
# t_v = v/H * readout, so the blades bend and break apart (the classic phone photo of a
# propeller). Compare --set camera.shutter.type=global: the same blades, straight, barely blurred.
# The propeller is rendered in 384 time slices (each traces only the few rows exposed during it);
# meta.json -> time lists the shutter, motion and slices.
name: rolling_shutter
render: {spp: 16, seed: 0, integrator: direct, time_slices: 384}
camera:
  model: pinhole
  sensor: {width_mm: 24.0, resolution: [256, 256]}
  focal_length_mm: 35.0
  exposure_s: 0.00025
  shutter: {type: rolling, readout_s: 0.0333, direction: top_to_bottom}
  radiometry: radiance
objects:
  - {type: rectangle, center: [0, 0, 3.0], size: [4, 4], normal: [0, 0, -1], emission: [0.55, 0.7, 0.9]}
  - type: mesh
    file: meshes/propeller.obj
    transform: {translate: [0, 0, 2.0], scale: 0.6}
    reflectance: 0.15
    motion: {angular_velocity_deg_s: [0, 0, 16200.0]}
lights:
  - {type: constant, radiance: 0.6}
