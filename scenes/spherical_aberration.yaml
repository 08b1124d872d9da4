# Spherical aberration of a real singlet: the f = 50 mm N-BK7 plano-convex lens (Thorlabs LA1131)
# at f/2, FLAT side toward the scene, focused at infinity (the paraxial focus). Each far white
# point becomes a bright core inside a wide halo: the outer zone of the lens focuses short of the
# paraxial focus ("outer portions of the lens yield smaller focal lengths"). Turned round
# (camera.lens.file: plano_convex_50mm, convex side first) the halo shrinks about fourfold
# (lenssim validate: lens_system.spherical[flat-first] and [convex-first]; tests/physics/test_lens_system.py).
name: spherical_aberration
render: {spp: 256, seed: 0, integrator: direct}
camera:
  model: lens_system
  lens:
    surfaces:
      - {radius_mm: 0, thickness_mm: 5.34, material: {catalog: Schott, glass: N-BK7}, semi_diameter_mm: 12.7, stop: true}
      - {radius_mm: -25.75, semi_diameter_mm: 12.7}
  f_number: 2.0
  sensor: {width_mm: 12.0, resolution: [360, 240]}
  pose: {position: [0, 0, 0], look_at: [0, 0, 1], up: [0, -1, 0]}
objects:
  - {type: sphere, name: centre, center: [0.0, 0.0, 1000.0], radius: 2.0, emission: 50.0}
  - {type: sphere, name: right, center: [60.0, 0.0, 1000.0], radius: 2.0, emission: 50.0}
  - {type: sphere, name: top_left, center: [-55.0, -35.0, 1000.0], radius: 2.0, emission: 50.0}
lights: []
