name: freq_sweep
description: >
  Axial excitation frequency sweep around the stick-slip frequency, at four
  excitation amplitudes (0 kN is the unexcited reference at every frequency).
base:
  simulation.duration_s: 1000            # the excited runs take up to ~700 s to lock or settle
  metrics.window_start_s: 300            # 30 % of the run: the start-up transient is left out
grid:
  excitation.frequency_rad_s: {linspace: [0.05, 1.5, 30]}
  excitation.amplitude_kn: [0, 10, 25, 40]
report:
  maps:
    - {x: excitation.frequency_rad_s, y: excitation.amplitude_kn}
