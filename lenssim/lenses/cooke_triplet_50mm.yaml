# Cooke triplet 50 mm f/4, 20 deg half field, Schott N-LAK9 / N-SF5 / N-LAK9.
# Primary source: J. Sasian, Introduction to Lens Design (Cambridge University Press, 2019), the
# book's Cooke triplet example. The book was not read for this file: radii, thicknesses and glasses
# were taken from the transcription shipped with rayoptics 0.9.8, rayoptics/models/Sasian Triplet.roa
# (BSD-3-Clause, M. J. Hayford), and are those of that model; the semi-diameters are the
# ones rayoptics computes for the design's 12.5 mm entrance pupil and 20 deg field, rounded up to 0.01 mm,
# except the stop's: 4.666 mm, the axial marginal ray's height there, so that the entrance pupil is
# the design's 12.5 mm (f/4).
name: Cooke triplet 50 mm f/4 (Sasian)
source: "J. Sasian, Introduction to Lens Design (CUP 2019), Cooke triplet example; via rayoptics models/Sasian Triplet.roa"
surfaces:
  - {radius_mm: 23.713, thickness_mm: 4.831, material: N-LAK9, semi_diameter_mm: 10.01}
  - {radius_mm: 7331.288, thickness_mm: 5.86, semi_diameter_mm: 8.95}
  - {radius_mm: -24.456, thickness_mm: 0.975, material: N-SF5, semi_diameter_mm: 4.666, stop: true}
  - {radius_mm: 21.896, thickness_mm: 4.822, semi_diameter_mm: 4.74}
  - {radius_mm: 86.759, thickness_mm: 3.127, material: N-LAK9, semi_diameter_mm: 8.03}
  - {radius_mm: -20.4942, semi_diameter_mm: 8.34}
