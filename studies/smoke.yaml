name: smoke
description: Tiny end-to-end check for CI (4 short runs at 7 elements).
base:
  simulation.duration_s: 20
  string.n_elements: 7
  metrics.window_start_s: 5
grid:
  excitation.amplitude_kn: [0, 25]
  excitation.frequency_rad_s: [0.3, 0.6]
report:
  maps:
    - {x: excitation.frequency_rad_s, y: excitation.amplitude_kn}
