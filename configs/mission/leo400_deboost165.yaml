# The seed's chapter 6 mission: 400 km circular orbit, ~165 m/s retrograde deboost, coast to the
# 120 km entry interface, lift-up entry down to 7 km (parachute altitude).
kind: mission
name: leo400_deboost165
initial_mass_kg: 5280.0    # on orbit; the burn uses ~288 kg, so the capsule enters at ~4992 kg
orbit:
  altitude_km: 400.0
  inclination_deg: 51.6
  raan_deg: 0.0
  arg_latitude_deg: 0.0
deboost:
  start_s: 600.0           # time on orbit before the burn
  delta_v_ms: 165.0
  pitch_deg: 0.0
  yaw_deg: 0.0
entry:
  interface_altitude_km: 120.0
  terminal_altitude_km: 7.0
  bank_deg: 0.0
vehicle: ../vehicle/capsule.yaml
integrator:
  method: rk4
  entry_step_s: 1.0
  orbit_step_s: 10.0
  burn_step_s: 2.0
