name: mesh_convergence
description: >
  Element-count convergence of the three reference experiments (linear ROP law):
  how many elements the stick-slip and WOB results need.
base:
  simulation.duration_s: 200            # the excited runs lock onto the excitation after ~60 s
  metrics.window_start_s: 60            # 30 % of the run: the start-up transient is left out
  rock.rop_law: linear
grid:
  string.n_elements: [3, 4, 5, 7, 10, 14, 20, 28, 40, 56, 80, 112, 160, 200]
zip:                                    # experiment 1, 2, 3
  excitation.amplitude_kn: [0, 25, 25]
  top_drive.kd: [0, 0, 1.0e+4]          # N s/m
  # ω_ex = 0.286 rad/s: experiment 1's limit-cycle bit-speed frequency (period 21.97 s), see README
  excitation.frequency_rad_s: [0.286, 0.286, 0.286]
