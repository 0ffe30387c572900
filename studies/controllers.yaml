name: controllers
description: >
  Stick-slip mitigation on the WOB x speed map of wob_rpm_map (ε = 2 rad/s)
  and stick_slip_map (ε = 0.5 rad/s): the reference PI top drive, the
  impedance-matched top drive (k_p = J √(G ρ)), the SoftSpeed-tuned PI
  (k_p = J √(G ρ), k_i = J_top ω_s²), and the reference PI with the reference
  study's axial excitation (25 kN at 0.286 rad/s, the stick-slip frequency).
base:
  simulation.duration_s: 900            # stick-slip periods reach ~200 s at low speed with eps = 0.5
  metrics.window_start_s: 270            # 30 % of the run: the start-up transient is left out
  excitation.frequency_rad_s: 0.286     # only felt where the amplitude is not zero
grid:
  rock.eps_rad_s: [2.0, 0.5]
  rock.wob_kn: {range: [60, 200, 10]}           # 15 values [kN]
  top_drive.target_rpm: {range: [40, 200, 10]}  # 17 values [RPM]
zip:
  top_drive.controller: [pi, impedance, softspeed, pi]
  excitation.amplitude_kn: [0, 0, 0, 25]
outputs:
  timeseries: false
report:
  maps:
    - {x: top_drive.target_rpm, y: rock.wob_kn}
