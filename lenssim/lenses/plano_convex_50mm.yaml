# Plano-convex singlet, f = 50 mm, N-BK7, 25.4 mm diameter, convex side toward the object:
# Thorlabs LA1131 (Thorlabs catalogue data sheet: R = 25.8 mm, centre thickness 5.3 mm, f = 50.0 mm,
# back focal length 46.5 mm). Paraxial check: f = R/(n_d - 1) = 25.8/0.5168 = 49.92 mm; BFL = f - t/n_d.
# The stop is at the convex face. Reverse the list (and the radius signs) for the flat side first.
name: Plano-convex singlet 50 mm (Thorlabs LA1131)
source: "Thorlabs LA1131 data sheet (N-BK7, R = 25.8 mm, tc = 5.3 mm, 25.4 mm diameter)"
surfaces:
  - {radius_mm: 25.8, thickness_mm: 5.3, material: {catalog: Schott, glass: N-BK7}, semi_diameter_mm: 12.7, stop: true}
  - {radius_mm: 0, semi_diameter_mm: 12.7}
