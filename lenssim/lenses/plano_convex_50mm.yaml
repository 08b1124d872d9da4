# Plano-convex singlet, f = 50 mm, N-BK7, 25.4 mm diameter, convex side toward the object:
# Thorlabs LA1131(-A).
# Primary source: the manufacturer's published Zemax file LA1131-A.ZMX (R = 25.75 mm, centre
# thickness 5.34 mm, N-BK7, diameter 25.4 mm). That file itself was not read for this one: the
# values were taken from two third-party transcriptions of it, which agree with each other
# (checked 2026-12-16): wagenadl/octave-wagenaarlab lib/zmxtracer/lenses/la1131.m (generated from
# Thorlabs' LA1131-A.ZMX; CURV 0.0388349514563107, tc 5.34) and vccimaging/DiffOptics
# examples/lenses/ThorLabs/LA1131.txt (R 25.75, 5.34). Thorlabs' data sheet gives the same values
# rounded (R = 25.8 mm, tc = 5.3 mm; an earlier version of this file used those).
# Paraxial check: f = R/(n_d - 1) = 25.75/0.5168 = 49.83 mm; BFL = f - t/n_d = 46.31 mm.
# The stop is at the convex face. Reverse the list (and the radius signs) for the flat side first.
name: Plano-convex singlet 50 mm (Thorlabs LA1131)
source: "Thorlabs LA1131-A.ZMX, the manufacturer's Zemax file (N-BK7, R = 25.75 mm, tc = 5.34 mm, 25.4 mm diameter; the data sheet rounds them), values via two third-party transcriptions of it"
surfaces:
  - {radius_mm: 25.75, thickness_mm: 5.34, material: {catalog: Schott, glass: N-BK7}, semi_diameter_mm: 12.7, stop: true}
  - {radius_mm: 0, semi_diameter_mm: 12.7}
