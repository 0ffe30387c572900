name: smoke
description: Tiny end-to-end check for CI (4 runs at 7 elements).
base:
  simulation.duration_s: 200            # long enough for the runs to settle
  string.n_elements: 7
  metrics.window_start_s: 60            # 30 % of the run: the start-up transient is left out
grid:
  excitation.amplitude_kn: [0, 25]
  excitation.frequency_rad_s: [0.3, 0.6]
report:
  maps:
    - {x: excitation.frequency_rad_s, y: excitation.amplitude_kn}
