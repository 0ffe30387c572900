name: sensitivity
description: >
  Which drilling and control settings drive mean ROP and stick-slip severity?
  First-order and total Sobol indices of both outputs over eight settings: WOB,
  target speed, PI gains k_p and k_i, the bit-rock regularization speed ε, the
  axial excitation's frequency and amplitude, and the axial feedback gain k_d.
base:
  simulation.duration_s: 500            # 96 % settle (82 % at 200 s)
  metrics.window_start_s: 150           # 30 % of the run: the start-up transient is left out
sensitivity:
  method: sobol
  n: 256                                # 256 x (8 + 2) = 2560 runs
  seed: 1
  ranges:
    rock.wob_kn: [80, 160]
    top_drive.target_rpm: [60, 140]
    top_drive.kp: [100, 400]
    top_drive.ki: [50, 200]
    rock.eps_rad_s: [0.5, 4.0]
    excitation.frequency_rad_s: [0.05, 1.2]   # below the first axial mode (1.71 rad/s)
    excitation.amplitude_kn: [0, 30]
    top_drive.kd: [0, 1.0e5]
  outputs: [rop_mean_m_h, stick_slip_severity]
outputs:
  timeseries: false                     # 2560 histories would be ~120 MB
