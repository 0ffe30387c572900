name: field_deviated
description: >
  Stick-slip map of the shipped string in a deviated well
  (strings/deviated_3000m.yaml: the string of field_vertical, kicked off at
  500 m, built at 3°/30 m to 60° and held to 3 000 m MD, soft-string wall
  friction μ_s 0.30 / μ_k 0.25, 10 ppg mud), on bottom over target WOB and
  top-drive speed, and rotating off bottom (the row at WOB 0) over the same
  speeds. Compare with field_vertical, the same string in a vertical well:
  the wall takes most of the surface torque, and its static-to-kinetic drop
  drives stick-slip of its own.
base:
  string.sections: {ref: deviated_3000m}
  string.element_length_m: 10
  string.damping_model: stiffness       # as in the string file: 1 % on the first modes
  string.damping_ratio: 0.01
  bit.mass_kg: 300
  bit.inertia_kg_m2: 2.0
  bit.diameter_m: 8.5 in
  well.mud_density_kg_m3: 10 ppg
  well.kickoff_depth_m: 500
  well.build_rate_deg_30m: 3.0
  well.hold_inclination_deg: 60
  well.normal_force: soft_string
  well.friction_static: 0.30
  well.friction_kinetic: 0.25
  simulation.duration_s: 400            # stick-slip periods of 20-60 s: 4+ cycles in the window
  metrics.window_start_s: 120
zip:                                    # WOB 0 is the string rotating off bottom
  bit.on_bottom: [false, true, true, true, true, true, true]
  rock.wob_kn: [0, 40, 60, 80, 100, 140, 180]
grid:
  top_drive.target_rpm: {range: [40, 180, 20]}  # 8 values [RPM]
report:
  units: oilfield                       # klbf, kft·lbf, ft/h: the report in field units
  maps:
    - {x: top_drive.target_rpm, y: rock.wob_kn}
