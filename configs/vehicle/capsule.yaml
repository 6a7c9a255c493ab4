# Crew capsule of the seed report (section 5.2, Table 2), with the defaults the seed leaves open.
kind: vehicle
name: capsule_3p1m
mass_kg: 5000.0            # seed 5.4 nominal entry mass
reference_area_m2: 7.548   # not in the seed: a 3.1 m diameter capsule, pi * 1.55^2
nose_radius_m: 3.7         # Sutton-Graves effective nose radius, about 1.2 diameters
isp_s: 300.0               # deboost engines (not in the seed; a bipropellant value)
thrust_n: 4000.0           # deboost thrust (not in the seed): a 165 m/s burn takes about 210 s
aero:                      # seed Table 2: trim AoA, CL, CD against Mach (L/D = 0.2)
  mach: [0.0, 30.0]
  aoa_deg: [-15.0, -15.0]
  cl: [0.25, 0.25]
  cd: [1.25, 1.25]
