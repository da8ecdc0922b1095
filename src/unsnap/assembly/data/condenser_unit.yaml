# Built-in example: the outdoor unit of an air conditioner (condenser unit).
# SI units (m, kg, N); angles in degrees where the field name ends in _deg.
# World: z up, origin on the table top under the housing; the front cover is on the -y face.
# Meshes are generated in code (unsnap.assembly.condenser); hooks, windows and slots are
# cut where the mates below put them.
name: condenser_unit
target: front_cover

parts:
  - name: housing
    mass: 15.0
    pose: {position: [0.0, 0.0, 0.0], quat: [1.0, 0.0, 0.0, 0.0]}
    generator:
      name: condenser_housing
      params: {size: [0.8, 0.3, 0.55], wall: 0.0025, fan_center_xz: [-0.1, 0.29], fan_radius: 0.19}
  - name: front_cover
    mass: 1.5
    # cover frame: bottom centre of the housing's front face
    pose: {position: [0.0, -0.15, 0.0], quat: [1.0, 0.0, 0.0, 0.0]}
    generator:
      name: condenser_cover
      params: {housing_size: [0.8, 0.3, 0.55], gap: 0.0005, thickness: 0.003, flange_depth: 0.06,
               fan_center_xz: [-0.1, 0.29], fan_radius: 0.2}

# Side tabs: tongues in the side flanges whose lips reach into windows in the housing's side
# walls; the cover is held sideways by the flanges, so they release with a straight pull.
# Top hooks: tongues in the top flange whose lips reach into slots in the housing's roof; the
# cover's top edge can lift, so a pull tilted upward releases them with less force.
mates:
  - &side_tab
    name: side_tab_right_lower
    kind: side_tab
    hook_part: front_cover
    catch_part: housing
    root: {position: [0.402, 0.012, 0.15], separation_axis: [0, -1, 0], deflection_axis: [1, 0, 0]}
    beam: {length: 0.025, thickness: 0.003, width: 0.010}
    undercut: 0.0015
    entry_angle_deg: 30
    return_angle_deg: 45
    material: PP
    root_compliance: {k_t: 1.0e5, k_a: 2.0e5, k_r: 10.0}
  - <<: *side_tab
    name: side_tab_right_upper
    root: {position: [0.402, 0.012, 0.40], separation_axis: [0, -1, 0], deflection_axis: [1, 0, 0]}
  - <<: *side_tab
    name: side_tab_left_lower
    root: {position: [-0.402, 0.012, 0.15], separation_axis: [0, -1, 0], deflection_axis: [-1, 0, 0]}
  - <<: *side_tab
    name: side_tab_left_upper
    root: {position: [-0.402, 0.012, 0.40], separation_axis: [0, -1, 0], deflection_axis: [-1, 0, 0]}
  - &top_hook
    name: top_hook_left
    kind: top_hook
    hook_part: front_cover
    catch_part: housing
    root: {position: [-0.25, 0.012, 0.552], separation_axis: [0, -1, 0], deflection_axis: [0, 0, 1]}
    beam: {length: 0.020, thickness: 0.003, width: 0.012}
    undercut: 0.002
    entry_angle_deg: 30
    return_angle_deg: 40
    material: PP
    root_compliance: {k_t: 1.0e5, k_a: 2.0e5, k_r: 8.0}
  - <<: *top_hook
    name: top_hook_centre
    root: {position: [0.0, 0.012, 0.552], separation_axis: [0, -1, 0], deflection_axis: [0, 0, 1]}
  - <<: *top_hook
    name: top_hook_right
    root: {position: [0.25, 0.012, 0.552], separation_axis: [0, -1, 0], deflection_axis: [0, 0, 1]}
