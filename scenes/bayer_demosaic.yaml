# Bayer mosaic and demosaicing: a photograph on a card that fills the frame of a 50 mm f/8 lens at
# one texel per pixel, through the whole sensor chain (RGGB mosaic, EMVA 1288 noise, 12-bit ADC,
# white balance on the mosaic, Menon 2007, sRGB; the order in docs/pipeline.md). raw.png shows
# the mosaic in its filter colours (zoom in).
# Compare `--set pipeline.demosaic=bilinear` (softer, colour fringes on the mission patch's
# lettering) and `malvar2004`; tests/physics/test_demosaic_render.py scores the three (CPSNR).
#
# The photograph is scikit-image's astronaut (Eileen Collins; NASA, public domain), a JPEG
# (quality 95, no chroma subsampling) to stay small. Regenerate it with
#   python -c "from PIL import Image; from skimage import data; Image.fromarray(data.astronaut())
#   .save('scenes/textures/astronaut.jpg', quality=95, subsampling=0)"
# The card spans the field at 2 m: 6.4 mm × 2000 mm / 51.282 mm (the image distance) = 0.2496 m,
# so its 512 texels land on the 512 pixels. It is a 1 mm thick box, not a rectangle: a rectangle's
# texture v runs up the card and Mitsuba puts the image's top row at v = 0, which would mirror it
# top to bottom; the box's front face, turned 90° about z, shows it upright. The light falls along
# the axis with irradiance π W/m², so a white patch has radiance 1 W m⁻² sr⁻¹.
name: bayer_demosaic
render: {spp: 64, seed: 0, integrator: direct}
camera:
  model: thin_lens
  exposure_s: 0.0035          # white collects ≈ 11 700 e⁻ in red; the 12-bit ADC clips at 16 124 e⁻
  sensor:
    width_mm: 6.4
    resolution: [512, 512]
    cfa: RGGB
    full_well_e: 30000
    read_noise_e: 2.0
    gain_dn_per_e: 0.25
    adc_bits: 12
    black_level_dn: 64
    noise: true
  focal_length_mm: 50.0
  f_number: 8.0
  focus_distance_m: 2.0
objects:
  - {type: cube, name: photograph, center: [0, 0, 2.0005], size: [0.2496, 0.2496, 0.001],
     rotate: {axis: [0, 0, 1], angle_deg: 90}, reflectance: {image: textures/astronaut.jpg}}
lights:
  - {type: directional, direction: [0, 0, 1], irradiance: 3.14159265}
pipeline:
  demosaic: menon2007
  white_balance: {method: illuminant, illuminant: D65}
  color_correction: colorchecker
  output: srgb
