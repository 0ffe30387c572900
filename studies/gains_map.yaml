name: gains_map
description: >
  Top-drive PI gains: proportional 10..10^4 N m s/rad and integral 1..10^3 N m/rad
  (the reference point is kp = 200, ki = 100), no axial excitation.
base:
  simulation.duration_s: 3000           # k_i = 1-2 N m/rad takes ~1000 s to settle (periods to 800 s)
  metrics.window_start_s: 900            # 30 % of the run: the start-up transient is left out
grid:
  top_drive.kp: {logspace: [1, 4, 13]}  # N m s/rad, quarter decades
  top_drive.ki: {logspace: [0, 3, 13]}  # N m/rad, quarter decades
report:
  maps:
    - {x: top_drive.kp, y: top_drive.ki}
