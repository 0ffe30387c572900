# Aarsnes & Shor (2018), Well B at 2500 m measured depth, off bottom: the inputs of
# their public code as it runs (docs/validation.md, "Aarsnes & Shor Well B").
#
# Their code averages the four BHA sections (48.7 + 114.8 + 56.7 + 38.88 m) into one
# 230-m collar of mean area A_c, polar moment J_c and outer radius; the BHA section
# below is the tube with that outer radius (the friction's lever arm) whose area and
# polar moment have A_c's and J_c's ratio, with density and shear modulus scaled so
# that its weight and inertia per metre are 7850 kg/m³ · A_c and · J_c and its torsional
# stiffness 67 GPa · J_c. J_c is the corrected one, without the extra factor π of
# parameters_WellB.m (with it, no tube of that outer radius has J_c / A_c).
string.sections:
  - name: drill pipe
    length_m: 2270.0
    od_mm: 146.529
    id_mm: 123.024
    density_kg_m3: 7850.0
    shear_modulus_pa: 61.0e9
    viscous_damping_torsional: 0.014895
  - name: BHA (averaged as in the public code)
    length_m: 230.0
    od_mm: 194.2578
    id_mm: 121.1602
    density_kg_m3: 9912.52
    shear_modulus_pa: 84.6037e9
    viscous_damping_torsional: 0.0980065
string.element_length_m: 10.0
# Their torsional damping, as it acts in their code: dω/dt = −2 k_t Δt ω with k_t = 50 and
# their inner step Δt = 0.01 s / 12, a decay rate of 0.0833 1/s in every cell: per metre
# 0.0833 · ρJ of each section (the viscous_damping_torsional of each section above).
top_drive.inertia_kg_m2: 2900.0
top_drive.kp: 38000.0
top_drive.ki: 100000.0
top_drive.target_rpm: 40.0
bit.inertia_kg_m2: 1.0
bit.on_bottom: false
well.kickoff_depth_m: 500.0
well.build_rate_deg_30m: 1.6363636
well.hold_inclination_deg: 60.0
well.normal_force: weight
well.friction_static: 0.3
well.friction_kinetic: 0.195
# Their friction law: a cell turning slower than 1.5 rad/s is held by up to the static
# friction, a faster one slides at the kinetic (a jump at 1.5 rad/s). Ours is that law
# regularized: static from v_s = 0.01 m/s up to 1.5 rad/s, then down to kinetic over
# v_st = 0.01 m/s (docs/model.md, wall friction).
well.friction_plateau_rad_s: 1.5
well.friction_speed_m_s: 0.01
well.friction_stribeck_m_s: 0.01
simulation.initial_rpm: 0.0
simulation.duration_s: 120.0
