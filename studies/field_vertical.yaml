name: field_vertical
description: >
  Stick-slip map of a real string: the shipped 3 000 m vertical string
  (strings/vertical_3000m.yaml: 2 660 m of 5" drill pipe with tool joints,
  140 m of heavy-weight pipe, 200 m of 6 1/2" collars, a 300-kg bit, 10 ppg mud, 1 % stiffness-proportional damping)
  at 10-m elements, over target WOB and target top-drive speed, the reference
  PI gains and bit-rock law otherwise. The linear stability boundary is drawn
  over the map; compare with wob_rpm_map, the uniform reference string.
base:
  string.sections: {ref: vertical_3000m}
  string.element_length_m: 10
  string.damping_model: stiffness       # as in the string file: 1 % on the first modes
  string.damping_ratio: 0.01
  bit.mass_kg: 300
  bit.inertia_kg_m2: 2.0
  bit.diameter_m: 8.5 in
  well.mud_density_kg_m3: 10 ppg
  simulation.duration_s: 400            # stick-slip periods of 20-60 s: 4+ cycles in the window
  metrics.window_start_s: 120
grid:
  rock.wob_kn: {range: [40, 180, 20]}           # 8 values [kN]
  top_drive.target_rpm: {range: [40, 180, 20]}  # 8 values [RPM]
report:
  maps:
    - {x: top_drive.target_rpm, y: rock.wob_kn}
