name: aarsnes_shor_wellb
description: >
  Off-bottom stick-slip in Aarsnes & Shor's (2018) Well B
  (strings/aarsnes_shor_wellB.yaml: 2 270 m of 5 3/4" pipe and a 230-m BHA,
  kicked off at 500 m and built to 60° at 1 600 m, Coulomb wall friction with
  their static/kinetic ratio and their friction law), rotating off bottom,
  over surface speed and the ratio of kinetic to static friction (their fRat,
  with μ_s = 0.3). Their paper's finding: below a surface speed that grows as
  the ratio falls, the string sticks and slips off bottom; their closed-form
  bounds τ_max, τ_min of the surface torque are reported per run.
base:
  string.sections: {ref: aarsnes_shor_wellB}
  string.element_length_m: 10
  top_drive.inertia_kg_m2: 2900.0
  top_drive.kp: 38000.0
  top_drive.ki: 100000.0
  bit.inertia_kg_m2: 1.0
  bit.on_bottom: false
  well.kickoff_depth_m: 500.0
  well.build_rate_deg_30m: 1.6363636
  well.hold_inclination_deg: 60.0
  well.normal_force: weight
  well.friction_static: 0.3
  well.friction_plateau_rad_s: 1.5
  well.friction_speed_m_s: 0.01
  well.friction_stribeck_m_s: 0.01
  # Explicit Dormand–Prince: the default picks the Rosenbrock method for wall friction's
  # steep slope at rest, which here takes 3 times the steps and 6 times the CPU
  # (177 473 steps, 18.8 s against 55 505, 3.3 s for 20 s at 40 RPM).
  simulation.method: fast-rk
  simulation.initial_rpm: 0.0
  simulation.duration_s: 120.0
  metrics.window_start_s: 60
grid:
  top_drive.target_rpm: [20, 30, 40, 50, 60, 80, 100, 120]
  well.friction_kinetic: [0.195, 0.24, 0.27]   # fRat 0.65, 0.8, 0.9
report:
  maps:
    - {x: top_drive.target_rpm, y: well.friction_kinetic}
  # Off bottom there is no ROP to win: the best setting is the smoothest rotation.
  objective:
    minimize: stick_slip_severity
