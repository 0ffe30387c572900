name: wob_rpm_map
description: >
  Classic stick-slip stability map over target weight on bit and target
  top-drive speed, without axial excitation.
base:
  simulation.duration_s: 400            # periods up to ~70 s at low speed: 4+ cycles in the window
  metrics.window_start_s: 120            # 30 % of the run: the start-up transient is left out
grid:
  rock.wob_kn: {range: [60, 200, 10]}           # 15 values [kN]
  top_drive.target_rpm: {range: [40, 200, 10]}  # 17 values [RPM]
report:
  maps:
    - {x: top_drive.target_rpm, y: rock.wob_kn}
