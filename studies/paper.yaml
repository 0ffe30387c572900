name: paper
description: >
  The reference study's three experiments (constant WOB; varying WOB at the
  bit-speed oscillation frequency; varying WOB with axial velocity feedback),
  each with both ROP laws, at the reference operating point (7 elements; 200 s,
  twice the reference study's 100 s, so that the excited runs settle).
base:
  simulation.duration_s: 200            # the excited runs lock onto the excitation after ~60 s
  string.n_elements: 7
  metrics.window_start_s: 60            # 30 % of the run: the start-up transient is left out
grid:
  rock.rop_law: [linear, regularized]
zip:                                    # experiment 1, 2, 3
  excitation.amplitude_kn: [0, 25, 25]
  top_drive.kd: [0, 0, 1.0e+4]          # N s/m
  # ω_ex = 0.286 rad/s: experiment 1's limit-cycle bit-speed frequency (period 21.97 s), see README
  excitation.frequency_rad_s: [0.286, 0.286, 0.286]
