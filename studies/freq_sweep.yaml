name: freq_sweep
description: >
  Axial excitation frequency sweep around the stick-slip frequency, at four
  excitation amplitudes (0 kN is the unexcited reference at every frequency).
base:
  simulation.duration_s: 150
  metrics.window_start_s: 50            # skip the spin-up transient
grid:
  excitation.frequency_rad_s: {linspace: [0.05, 1.5, 30]}
  excitation.amplitude_kn: [0, 10, 25, 40]
report:
  maps:
    - {x: excitation.frequency_rad_s, y: excitation.amplitude_kn}
