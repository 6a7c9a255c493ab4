# Default dispersions of EntryGuidance-v0 (training and the shipped 200-case set).
# normal: mean, std (1 sigma), clip at about 3 sigma. Scales multiply the nominal value.
kind: dispersions
name: standard
mass_scale: {dist: normal, mean: 1.0, std: 0.01, clip: [0.97, 1.03]}
cl_scale: {dist: normal, mean: 1.0, std: 0.05, clip: [0.85, 1.15]}
cd_scale: {dist: normal, mean: 1.0, std: 0.03, clip: [0.91, 1.09]}
density_scale: {dist: normal, mean: 1.0, std: 0.07, clip: [0.8, 1.2]}
density_perturbation: {std: 0.03, correlation_km: 10.0}   # Gauss-Markov along altitude
deboost_delta_v_error_ms: {dist: normal, mean: 0.0, std: 1.5, clip: [-4.5, 4.5]}
deboost_pitch_deg: {dist: normal, mean: 0.0, std: 1.0, clip: [-3.0, 3.0]}
deboost_yaw_deg: {dist: normal, mean: 0.0, std: 1.0, clip: [-3.0, 3.0]}
interface_speed_error_ms: {dist: normal, mean: 0.0, std: 10.0, clip: [-30.0, 30.0]}   # interface start
interface_fpa_error_deg: {dist: normal, mean: 0.0, std: 0.05, clip: [-0.15, 0.15]}    # interface start
