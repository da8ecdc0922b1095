# Example: the snap-on front bezel of a desktop PC tower (mid-tower case), standing on the
# table with the bezel toward the arms (-y).
# SI units (m, kg, N); angles in degrees where the field name ends in _deg.
# World: z up, origin on the table top; the case stands 75 mm behind it (see below).
#
# Product and numbers (E = our estimate, not read from a catalogue or data sheet here):
# - Case 210 x 450 x 450 mm (W x D x H), 7.5 kg (steel chassis, no parts fitted): the size
#   and weight class of ATX mid-tower cases (E: recalled, not checked against a data sheet).
# - Bezel: 3 mm PC/ABS plate with 30 mm skirts on the sides and top, a 20 mm pull lip along
#   its top edge (E; a 2.5 mm, 0.39 kg bezel came off in 3 of seeds 0-4 only: seed 1 overloaded
#   the pulling mount, 164 N at the pull's start, seed 4's pulling arm hit a joint limit on
#   its way to the lip); the chassis drawn as a 2.5 mm shell (its steel sheet is thinner, ~0.8 mm,
#   E; the box decomposition merges cuts closer than 0.5 mm, and the walls only carry the
#   windows).
# - Hooks (E, inside the ranges of unsnap.experiments.generate, whose sources are listed
#   there; root springs as the generator's, k_r for a deflection magnification Q = 1.5, after
#   Suri et al. 2000's flexible base):
#   side tabs L = 12 mm, h = 2 mm, b = 6 mm, undercut 0.8 mm, entry 30, return 35 deg;
#   top hooks L = 15 mm, h = 2 mm, b = 8 mm, undercut 1.0 mm, entry 30, return 40 deg.
# - PC/ABS: E, permissible strain and friction from the materials table (materials.py).
# - Bezel mass: mesh volume x 1150 kg/m^3 (PC/ABS, generate.DENSITY), rounded.
# - Lugs 30 mm out of the side walls near the front: not on a real case (E); the Hand-E's
#   50 mm stroke cannot span the 210 mm case, so the fixation arm needs them.
# - Where it stands: with its front at y = -0.225 (the case centred on the origin) the
#   pulling arm ran into A4's limit, the wrist near A6 = 0, on its way to the lip in seeds
#   0, 1, 3 and 4 of a first (2.5 mm ABS bezel) version; 75 mm further back, its front at
#   y = -0.15 as the built-in condenser cover's, the arm reaches it.
# Mates: a ring of six hooks round the bezel's edge: four side tabs, held sideways by the
# opposite skirt (guided), and two top hooks whose edge can lift (free, no bottom skirt):
# the least-force pull is tilted upward (diagonal, two arrows).
name: pc_tower_bezel
target: bezel

parts:
  - name: chassis
    mass: 7.5
    pose: {position: [0.0, 0.075, 0.0], quat: [1.0, 0.0, 0.0, 0.0]}
    generator:
      name: open_box
      params: {size: [0.21, 0.45, 0.45], wall: 0.0025, lug_size: [0.004, 0.03, 0.04],
               lug_center_yz: [-0.15, 0.35]}
  - name: bezel
    mass: 0.47
    # bezel frame: bottom centre of the chassis' front face
    pose: {position: [0.0, -0.15, 0.0], quat: [1.0, 0.0, 0.0, 0.0]}
    generator:
      name: skirted_lid
      params: {box_size: [0.21, 0.45, 0.45], gap: 0.0005, thickness: 0.003, skirt_depth: 0.03,
               skirts: [left, right, top], lip_depth: 0.02, bottom_clearance: 0.005}

mates:
  - &side_tab
    name: side_tab_right_lower
    kind: side_tab
    hook_part: bezel
    catch_part: chassis
    root: {position: [0.1065, 0.005, 0.12], separation_axis: [0, -1, 0], deflection_axis: [1, 0, 0]}
    beam: {length: 0.012, thickness: 0.002, width: 0.006}
    undercut: 0.0008
    entry_angle_deg: 30
    return_angle_deg: 35
    material: PC/ABS
    root_compliance: {k_t: 1.0e5, k_a: 2.0e5, k_r: 7.2}
  - <<: *side_tab
    name: side_tab_right_upper
    root: {position: [0.1065, 0.005, 0.33], separation_axis: [0, -1, 0], deflection_axis: [1, 0, 0]}
  - <<: *side_tab
    name: side_tab_left_lower
    root: {position: [-0.1065, 0.005, 0.12], separation_axis: [0, -1, 0], deflection_axis: [-1, 0, 0]}
  - <<: *side_tab
    name: side_tab_left_upper
    root: {position: [-0.1065, 0.005, 0.33], separation_axis: [0, -1, 0], deflection_axis: [-1, 0, 0]}
  - &top_hook
    name: top_hook_left
    kind: top_hook
    hook_part: bezel
    catch_part: chassis
    root: {position: [-0.05, 0.005, 0.4515], separation_axis: [0, -1, 0], deflection_axis: [0, 0, 1]}
    beam: {length: 0.015, thickness: 0.002, width: 0.008}
    undercut: 0.001
    entry_angle_deg: 30
    return_angle_deg: 40
    material: PC/ABS
    root_compliance: {k_t: 1.0e5, k_a: 2.0e5, k_r: 6.63}
  - <<: *top_hook
    name: top_hook_right
    root: {position: [0.05, 0.005, 0.4515], separation_axis: [0, -1, 0], deflection_axis: [0, 0, 1]}
