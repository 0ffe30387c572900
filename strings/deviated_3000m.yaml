# The string of vertical_3000m.yaml in a deviated well: vertical to 500 m, a build of
# 3°/30 m to 60° (at 1 100 m MD) and a 60° tangent to 3 000 m MD, with soft-string wall
# friction in water-based mud (μ_s 0.30 static, μ_k 0.25 kinetic: the open-hole range of
# torque-and-drag practice). `pipeline simulate --config strings/deviated_3000m.yaml`.
string.sections:
  - name: drill pipe            # 5" 19.5 ppf grade S, NC50 tool joints, range 2
    length_m: 2660
    od_mm: 5 in
    id_mm: 108.6
    tool_joint: {od_mm: 6.625 in, id_mm: 3.25 in, length_m: 0.5, spacing_m: 9.1}
  - name: HWDP                  # 5" heavy-weight pipe, 3" bore
    length_m: 140
    od_mm: 5 in
    id_mm: 76.2
    tool_joint: {od_mm: 6.625 in, id_mm: 3.0625 in, length_m: 1.2, spacing_m: 9.3}
  - name: drill collars         # 6 1/2" x 2 13/16" slick collars
    length_m: 200
    od_mm: 6.5 in
    id_mm: 71.4
string.element_length_m: 10
# Damping of the pipe in mud: 1 % of critical on the first flexible mode of each field,
# proportional to stiffness, so the short waves a 10-m mesh carries die out (undamped, they
# ring on and cost the integrator 100 times the steps) and the rigid rotation feels none.
string.damping_model: stiffness
string.damping_ratio: 0.01
bit.mass_kg: 300
bit.inertia_kg_m2: 2.0
bit.diameter_m: 8.5 in
well.mud_density_kg_m3: 10 ppg
well.kickoff_depth_m: 500
well.build_rate_deg_30m: 3.0
well.hold_inclination_deg: 60
well.azimuth_deg: 0
well.normal_force: soft_string
well.friction_static: 0.30
well.friction_kinetic: 0.25
