# Seed chapter 4/6: the steeper 200 m/s deboost from 400 km.
kind: mission
name: leo400_deboost200
initial_mass_kg: 5340.0
orbit: {altitude_km: 400.0, inclination_deg: 51.6}
deboost: {start_s: 600.0, delta_v_ms: 200.0}
entry: {interface_altitude_km: 120.0, terminal_altitude_km: 7.0, bank_deg: 0.0}
vehicle: ../vehicle/capsule.yaml
