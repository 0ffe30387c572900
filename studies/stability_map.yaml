name: stability_map
description: >
  Linear stability of steady drilling over target WOB and target speed, without
  simulating: the growth rate of the leading torsional mode and of the
  controller mode at the steady state of every point (about 1.4 kN x 1.7 RPM
  spacing), for both regularizations of the bit-rock law. Its zero contour is
  the stick-slip boundary that wob_rpm_map and stick_slip_map approach cell by
  cell.
analysis: stability
grid:
  rock.eps_rad_s: [2.0, 0.5]
  rock.wob_kn: {linspace: [60, 200, 99]}
  top_drive.target_rpm: {linspace: [40, 200, 97]}
report:
  maps:
    - {x: top_drive.target_rpm, y: rock.wob_kn}
