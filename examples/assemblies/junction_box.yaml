# Example: the snap-on lid of a surface-mount electrical junction box, screwed to a
# mounting board that stands upright on the table (a stand-in for the wall the box is
# installed on), the lid toward the arms (-y).
# SI units (m, kg, N); angles in degrees where the field name ends in _deg.
# World: z up, origin on the table top under the board.
#
# Product and numbers (E = our estimate, not read from a catalogue or data sheet here):
# - Box 240 x 190 x 90 mm (W x H x D): a common size of the IP55/IP65 surface-mount box
#   ranges of electrical-installation makers (E: recalled, not checked against a catalogue).
# - Walls 3 mm, PP box and lid (E: typical of moulded boxes of this size).
# - Board 450 x 500 x 18 mm MDF at 750 kg/m^3 (E: a typical MDF density) on a 150 mm MDF
#   foot; the box on it 200 mm above the table (at table height the pulling arm cannot
#   reach a lid this low: see ups_battery_door.yaml). Box and board are one rigid part of
#   4.3 kg (volumes x densities) whose 18 mm edge the fixation arm pinches.
# - Why the board. A first version, a 190 x 140 x 70 mm, 2.5 mm box of 0.17 kg standing
#   free on the table with fixing lugs, failed in the fixation grasp: the Hand-E closes at
#   its lowest force (20 N) until both fingers touch, and the first finger shoved the box
#   (its friction on the table is 0.8 N); in the simulation that knocked the lid off its
#   hooks (seed 0: a 61 N hook peak and the lid 85 mm off during the fixation grasp).
#   Standing on its 18 mm edge alone the board rocked at the start and threw the lid off.
# - Why this size. On the 0.1 kg lid of that first box, four hooks under the session's
#   snap-fit law (teleop/build.SNAPFIT_LAW: a fixed 20 kN/m penalty spring per hook,
#   damping ratio 1) oscillated sideways and released within the first 0.5 s in a bare
#   cell with nothing touching the lid (also with three hooks); two hooks on it, or four
#   on this 0.21 kg lid, stay seated. It is the law's damping: with three hooks on the
#   0.1 kg lid and the same stiffness, damping ratios 0.3, 0.45 and 0.6 held them, 0.8
#   and 1 released them (the damping acts as an applied force, outside MuJoCo's implicit
#   integration).
# - Hooks: one on each of the four skirts, L = 12 mm, h = 2 mm, b = 8 mm, undercut 1.0 mm,
#   entry 30 deg, return 40 deg (E: inside the ranges of unsnap.experiments.generate, whose
#   sources are listed there); root springs as the generator's, k_r for a deflection
#   magnification Q = 1.5 (Suri et al. 2000's flexible base; E).
# - PP: E, permissible strain and friction from the materials table (materials.py).
# - Masses: mesh volumes x 905 kg/m^3 (PP, generate.DENSITY) and 750 kg/m^3 (MDF), rounded.
# - The lid's grip rib (4 mm thick, 30 mm out of the lid, 40 mm tall, at the hooks' centre)
#   stands for the pry slot of a real lid, which a parallel gripper cannot use (E). With a
#   20 mm pull lip along the lid's top edge instead, 0.1 m above the hooks' centre, the lid
#   came off in 5 of seeds 0-4 too, but peeled: the release force measured in the
#   simulation was 22-29 N against the 48.9 N the affordance predicts for a pull that
#   moves the lid without turning it; pulled by the rib it measured 34.8-38.3 N.
# Mates: four hooks, one per edge, each held sideways by the opposite skirt (guided): a
# straight pull.
#
# Not expressible yet: the annular snap of a round lid or a cable-gland cap, and torsional
# snaps. A mate here is one cantilever beam: its mechanics (affordance/snapfit.py: beam
# compliance plus root springs, P = y / C, W'), the simulation's force law at one tip point
# along a separation and a one-sided deflection axis (robots/sim/snapfits.py) and the
# tongue-and-lip cut (assembly/hook_geometry.py). An annular snap would need a mate type
# with an axis and a radius instead of a root frame, the annular relation for its
# deflection force (the ring's hoop stiffness through a geometry factor, as the Bayer /
# Covestro snap-fit guide gives it) with the same W' wedge relation for release, an
# axisymmetric force law (the deflection is radial, all round, so there is no lateral
# release direction and the direction search has nothing to tilt toward), a revolved bead
# and groove for the geometry, and a collision model for round parts: the box
# decomposition (robots/sim/boxes.py) turns curved faces into 10 mm stairs, coarser than a
# 20-40 mm cap's bead. A torsional snap would need a torsion bar's compliance in place of
# the beam's and the lever from the bar to the catch.
name: junction_box
target: lid

parts:
  - name: box
    mass: 4.3
    # the box frame: bottom centre of the box, 0.2 m above the table
    pose: {position: [0.0, 0.0, 0.2], quat: [1.0, 0.0, 0.0, 0.0]}
    generator:
      name: open_box
      params: {size: [0.24, 0.09, 0.19], wall: 0.003, board_size: [0.45, 0.50, 0.018],
               board_bottom_z: -0.2, board_foot: 0.15}
  - name: lid
    mass: 0.21
    # lid frame: bottom centre of the box's front face
    pose: {position: [0.0, -0.045, 0.2], quat: [1.0, 0.0, 0.0, 0.0]}
    generator:
      name: skirted_lid
      params: {box_size: [0.24, 0.09, 0.19], gap: 0.0005, thickness: 0.003, skirt_depth: 0.03,
               skirts: [left, right, top, bottom], rib_size: [0.004, 0.03, 0.04],
               rib_center_xz: [0.0, 0.095]}

mates:
  - &hook
    name: hook_right
    kind: side_tab
    hook_part: lid
    catch_part: box
    root: {position: [0.1215, 0.005, 0.095], separation_axis: [0, -1, 0], deflection_axis: [1, 0, 0]}
    beam: {length: 0.012, thickness: 0.002, width: 0.008}
    undercut: 0.001
    entry_angle_deg: 30
    return_angle_deg: 40
    material: PP
    root_compliance: {k_t: 1.0e5, k_a: 2.0e5, k_r: 4.57}
  - <<: *hook
    name: hook_left
    root: {position: [-0.1215, 0.005, 0.095], separation_axis: [0, -1, 0], deflection_axis: [-1, 0, 0]}
  - <<: *hook
    name: hook_top
    kind: top_hook
    root: {position: [0.0, 0.005, 0.1915], separation_axis: [0, -1, 0], deflection_axis: [0, 0, 1]}
  - <<: *hook
    name: hook_bottom
    kind: bottom_hook
    root: {position: [0.0, 0.005, -0.0015], separation_axis: [0, -1, 0], deflection_axis: [0, 0, -1]}
