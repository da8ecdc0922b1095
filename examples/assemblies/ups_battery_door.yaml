# Example: the snap-on battery-access door on the front of a small desktop UPS
# (uninterruptible power supply), standing on the table with the door toward the arms (-y).
# SI units (m, kg, N); angles in degrees where the field name ends in _deg.
# World: z up, origin on the table top under the unit. The unit stands on a 0.3 m riser
# block (a part of this file, not of the product): at table height the pulling arm cannot
# reach the door (see below).
#
# Product and numbers (E = our estimate, not read from a catalogue or data sheet here):
# - Body 100 x 290 x 160 mm (W x D x H), 5.0 kg with its sealed lead-acid battery: the size
#   and weight class of 600-850 VA desktop units (E: recalled, not checked against a data
#   sheet). A product this small must be this heavy for the cell: a light box is shoved
#   by the fixation gripper's first finger contact (measured: junction_box.yaml).
# - Walls 2.5 mm, ABS body and door (E: typical of moulded housings of this size).
# - Hooks: one side tab on each side skirt, L = 12 mm, h = 2 mm, b = 8 mm, undercut
#   0.8 mm, entry 30 deg, return 35 deg (E: inside the ranges of unsnap.experiments.generate,
#   whose sources are listed there); root springs as the generator's, k_r for a deflection
#   magnification Q = 1.5 (Suri et al. 2000's flexible base; E).
# - ABS: E, permissible strain and friction from the materials table (materials.py).
# - Door mass: mesh volume x 1050 kg/m^3 (ABS, generate.DENSITY), rounded.
# - Fixing lugs 30 mm out of the side walls: not on a real UPS (E); the Hand-E's 50 mm
#   stroke cannot span the 100 mm body, so the fixation arm needs them. The door's grip rib
#   (4 mm thick, 30 mm out of the door, 40 mm tall) stands for the thumb grip of a real
#   door (E).
# - Where it stands: on the table (z = 0), at y = 0 and at y = -0.1, the pulling (right)
#   arm stopped with "arm range of motion exceeded" on its way to the door's lip 0.16 m
#   above the table (seed 0; at y = 0 with A4 at -118 deg of its +-120 and A6 near 0, the
#   wrist singularity); at y = +0.1 the fixation arm reaches none of the lugs' grasps. On the riser the door's lip is 0.46 m up, as the built-in
#   condenser cover's is 0.55 m up.
# - Why a rib across x, not a pull lip along the top edge: the 0.08 kg door is light for
#   the pulling grasp. The Hand-E closes at its lowest force (20 N) until both fingers
#   touch, so a grasp off the feature's mid-plane first pushes the door along the closing
#   axis. Fingers on a lip close along z, where the side tabs leave the door 2 mm of play
#   (their windows' side play): with a 20 mm lip, seeds 0-4 released in 4 of 5, and in
#   seed 2 the door was 8 mm sideways and 6 mm up, off its hooks, when the pull began (the
#   run's hook peak, 76.5 N, came before the pull), then slipped in the fingers. Fingers on
#   the rib close along x, the axis the side tabs guide stiffly: 5 of 5.
# Mates: two side tabs, held sideways by the opposite skirt (guided): a straight pull.
name: ups_battery_door
target: door

parts:
  - name: riser
    mass: 20.0
    pose: {position: [0.0, 0.0, 0.15], quat: [1.0, 0.0, 0.0, 0.0]}
    primitive: {box: [0.3, 0.4, 0.3]}
  - name: body
    mass: 5.0
    pose: {position: [0.0, 0.0, 0.3], quat: [1.0, 0.0, 0.0, 0.0]}
    generator:
      name: open_box
      params: {size: [0.10, 0.29, 0.16], wall: 0.0025, lug_size: [0.004, 0.03, 0.03],
               lug_center_yz: [-0.05, 0.09]}
  - name: door
    mass: 0.08
    # door frame: bottom centre of the body's front face
    pose: {position: [0.0, -0.145, 0.3], quat: [1.0, 0.0, 0.0, 0.0]}
    generator:
      name: skirted_lid
      params: {box_size: [0.10, 0.29, 0.16], gap: 0.0005, thickness: 0.0025, skirt_depth: 0.028,
               skirts: [left, right, top], rib_size: [0.004, 0.03, 0.04],
               rib_center_xz: [0.0, 0.08]}

mates:
  - &side_tab
    name: side_tab_right
    kind: side_tab
    hook_part: door
    catch_part: body
    root: {position: [0.0515, 0.005, 0.08], separation_axis: [0, -1, 0], deflection_axis: [1, 0, 0]}
    beam: {length: 0.012, thickness: 0.002, width: 0.008}
    undercut: 0.0008
    entry_angle_deg: 30
    return_angle_deg: 35
    material: ABS
    root_compliance: {k_t: 1.0e5, k_a: 2.0e5, k_r: 10.7}
  - <<: *side_tab
    name: side_tab_left
    root: {position: [-0.0515, 0.005, 0.08], separation_axis: [0, -1, 0], deflection_axis: [-1, 0, 0]}
