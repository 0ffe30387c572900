name: stick_slip_map
description: >
  The stability map of wob_rpm_map with the bit-rock law four times less
  regularized (ε = 0.5 rad/s instead of 2 rad/s, closer to Coulomb friction).
  At the default ε the bit slows to about 8 RPM at worst but never stops; here
  it sticks, so the map shows where true stick-slip begins.
base:
  simulation.duration_s: 900            # stick-slip periods reach ~200 s at 40-50 RPM and high WOB
  metrics.window_start_s: 270            # 30 % of the run: the start-up transient is left out
  rock.eps_rad_s: 0.5
grid:
  rock.wob_kn: {range: [60, 200, 10]}           # 15 values [kN]
  top_drive.target_rpm: {range: [40, 200, 10]}  # 17 values [RPM]
report:
  maps:
    - {x: top_drive.target_rpm, y: rock.wob_kn}
