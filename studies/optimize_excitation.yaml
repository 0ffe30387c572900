name: optimize_excitation
description: >
  The reference study's question asked directly: which axial excitation frequency,
  amplitude and axial velocity-feedback gain k_d give the highest mean ROP while the
  stick-slip severity stays below 0.8 (the unexcited string reads 0.90)? Only valid
  runs count (no bit bounce, which the locked-bit model cannot represent, and a
  settled analysis window) that are not stalled.
base:
  simulation.duration_s: 300
  metrics.window_start_s: 100           # about 9 stick-slip cycles after the start-up
optimize:
  variables:
    excitation.frequency_rad_s: [0.05, 2.0]
    excitation.amplitude_kn: [0, 40]
    top_drive.kd: [0, 1.0e5]            # N s/m
  objective: {maximize: rop_mean_m_h}
  subject_to:
    stick_slip_severity: {max: 0.8}
    valid: true                         # also required without saying so; kept for the reader
  budget: 400
  batch: 8
  seed: 1
