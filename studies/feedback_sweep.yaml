name: feedback_sweep
description: >
  Axial direct velocity feedback gain (off, then 10^3..10^5 N s/m) against the
  excitation amplitude, excited at the bit-speed oscillation frequency.
base:
  simulation.duration_s: 150
  metrics.window_start_s: 50            # skip the spin-up transient
  excitation.frequency_rad_s: 0.286     # ω_ex from experiment 1 (period 21.97 s), see README
grid:
  top_drive.kd: [0, {logspace: [3, 5, 9]}]   # N s/m
  excitation.amplitude_kn: [0, 10, 25, 40]
report:
  maps:
    - {x: top_drive.kd, y: excitation.amplitude_kn}
