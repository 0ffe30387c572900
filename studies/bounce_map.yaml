name: bounce_map
description: >
  Where axial excitation of the top drive smooths the ROP, where it causes
  stick-slip and where it makes the bit bounce. Excitation frequency (0.05 to
  2.5 rad/s, across the first axial mode at 1.71 rad/s) against amplitude
  (0 to 60 kN), without and with the axial velocity feedback of experiment 3
  (k_d = 10^4 N s/m), under the unilateral bit-rock contact: the bit lifts off
  when the weight on bit falls to zero and hits the rock again (plastic impacts).
  Compare ROP std. dev. with the unexcited row (0 kN) for smoothing; the regime
  map shows stick-slip and bit bounce, the time-off-bottom map how much.
base:
  simulation.duration_s: 1000           # every run settles (40 sampled: 78 % at 150 s, 95 % at 400 s)
  metrics.window_start_s: 300           # 30 % of the run: the start-up transient is left out
  bit.contact: unilateral
  bit.restitution: 0.0
grid:
  excitation.frequency_rad_s: {linspace: [0.05, 2.5, 50]}   # step 0.05 rad/s
  excitation.amplitude_kn: {range: [0, 60, 5]}               # 13 values [kN]
  top_drive.kd: [0, 1.0e4]                                   # N s/m: off, experiment 3
report:
  maps:
    - {x: excitation.frequency_rad_s, y: excitation.amplitude_kn}
  # Here the bit may leave the rock, so a bouncing run is valid, but it hammers the cutters:
  # no bouncing run is a "best" setting, as no stick-slipping one is.
  objective:
    maximize: rop_mean_m_h
    subject_to:
      regime: {not_in: [stick-slip, bit-bounce]}
outputs:
  timeseries: false                     # 1300 histories would be ~200 MB
