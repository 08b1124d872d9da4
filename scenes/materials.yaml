# Mitsuba BSDFs on YAML objects: besides the diffuse `reflectance`, an object may name any Mitsuba
# BSDF plugin with its parameters (`bsdf: {type: ..., ...}`), checked against the plugin's
# parameters while the scene loads. Left to right: a mirror (a perfect conductor), glass
# (a smooth BK7 dielectric) and brushed aluminium (an anisotropic rough conductor, rough along one
# surface direction), over a checkerboard floor in front of a striped wall, lit by a large panel.
name: materials
render: {spp: 64, seed: 0, integrator: path, max_depth: 8}
camera:
  model: thin_lens
  sensor: {width_mm: 36.0, resolution: [384, 192]}
  focal_length_mm: 28.0
  f_number: 8.0
  focus_distance_m: 3.5
  pose: {position: [0.0, -1.1, -3.4], look_at: [0.0, -0.1, 0.0], up: [0, -1, 0]}
objects:
  - {type: rectangle, center: [0, 0.5, 0], size: [8, 8], normal: [0, -1, 0],
     reflectance: {checkerboard: {squares: [16, 16], colors: [0.8, 0.1]}}}
  - {type: rectangle, center: [0, -1.5, 2.0], size: [8, 4], normal: [0, 0, -1],
     reflectance: {checkerboard: {squares: [16, 1], colors: [[0.7, 0.2, 0.1], [0.1, 0.3, 0.7]]}}}
  - {type: sphere, center: [-1.1, 0.0, 0.0], radius: 0.5, name: mirror,
     bsdf: {type: conductor, material: none}}
  - {type: sphere, center: [0.0, 0.0, 0.0], radius: 0.5, name: glass,
     bsdf: {type: dielectric, int_ior: bk7, ext_ior: air}}
  - {type: sphere, center: [1.1, 0.0, 0.0], radius: 0.5, name: brushed_aluminium,
     bsdf: {type: roughconductor, material: Al, distribution: ggx, alpha_u: 0.05, alpha_v: 0.4}}
  - {type: rectangle, center: [0, -3.0, -1.0], size: [3, 2], normal: [0, 1, 0.3], emission: 4.0}
lights:
  - {type: constant, radiance: 0.3}
