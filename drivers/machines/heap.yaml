# yaml-language-server: $schema=../../docs/schemas/machine.schema.json
#
# HEAP: the Menzi Muck M545 with a 2-jaw rotating gripper, as in Wermelinger et al. (RA-L
# 2021). Offsets, axes and limits from leggedrobotics rsl_heap (heap_urdf: mm_parameters,
# mm_segments). Every arm joint has rpy 0 at its origin; pitch axes are +y, so a positive
# angle turns the link's x down (negative boom = boom up). Units: m, rad, kg, s.
#
# Joint rates: the public description gives cylinder stroke speeds (boom 0.132 m/s, dipper
# 0.371 m/s, pitch 0.398 m/s). The max_rate figures below are joint speeds estimated from
# them over assumed effective lever arms (boom 0.45 m, dipper 0.6 m, pitch 0.45 m); the tilt
# rate is not published and is our guess.
version: 1
name: heap
base_height: 0.53          # base origin above flat ground, on its legs
payload_max: 3000.0        # kg (paper)
joints:
  - {name: turn, type: continuous, axis: [0, 0, 1], parent: base, child: cabin,
     origin: {xyz: [0, 0, 0.516]}, max_rate: 1.047}
  - {name: boom, type: revolute, axis: [0, 1, 0], parent: cabin, child: boom,
     origin: {xyz: [0.703, -0.292, 0.5494]}, limits: [-1.34, 0.44], max_rate: 0.29}
  - {name: dipper, type: revolute, axis: [0, 1, 0], parent: boom, child: dipper,
     origin: {xyz: [2.84, 0, 0]}, limits: [0.58, 2.78], max_rate: 0.62}
  - {name: tele, type: prismatic, axis: [1, 0, 0], parent: dipper, child: tele,
     origin: {xyz: [0, 0, 0.369]}, limits: [0.0, 1.8], max_rate: 0.755}
  - {name: ee_pitch, type: revolute, axis: [0, 1, 0], parent: tele, child: roto_base,
     origin: {xyz: [2.0266, 0, 0]}, limits: [-0.35, 2.28], max_rate: 0.88}
  - {name: ee_roll, type: revolute, axis: [0, 0, 1], parent: roto_base, child: roto,
     origin: {xyz: [0.263, 0, 0.342]}, limits: [-0.698, 0.698], max_rate: 0.5}
  - {name: ee_yaw, type: continuous, axis: [1, 0, 0], parent: roto, child: end_effector,
     origin: {xyz: [0.147, 0, 0]}, max_rate: 0.898}
  - {name: gripper_base, type: fixed, parent: end_effector, child: gripper,
     origin: {xyz: [0.148, 0, -0.149]}}
links:
  - name: base
    collision: [{size: [1.15, 1.8, 0.475], center: [0, 0, 0.225]}]
  - name: cabin
    mass: 4400
    collision:
      - {size: [1.6, 2.0, 0.5], center: [0, 0, 0.25]}
      - {size: [1.7, 1.45, 1.3], center: [0, 0.25, 1.1]}
  - {name: boom, mass: 1400, collision: [{size: [3.0, 0.4, 0.25], center: [1.3, 0, -0.05]}]}
  - {name: dipper, mass: 1220, collision: [{size: [2.7, 0.25, 0.35], center: [0.15, 0, 0.32]}]}
  - {name: tele, mass: 530, collision: [{size: [2.8, 0.25, 0.3], center: [0.6, 0.019, 0]}]}
  - {name: roto_base}
  - {name: roto, mass: 510}
  - {name: end_effector}
  - {name: gripper, mass: 780}
gripper:
  link: gripper
  # Tool centre point: 1.588 m along and 0.367 m off the pitch axis at tilt = rotator = 0.
  tcp: {xyz: [1.030, 0, 0.174]}
  # The jaws pivot about the gripper's z axis at (pivot_x, ±pivot_separation/2) and close
  # along its y. A jaw is a box: length along the jaw, width along z, thickness along y.
  pivot_x: 0.40
  pivot_separation: 0.82
  jaw_angle_limits: [-0.8, 0.8]   # outward positive
  jaw: {length: 0.9, width: 0.6, thickness: 0.3}
  palm: {size: [0.3, 1.0, 0.6], center: [0.25, 0, 0.174]}
  max_aperture: 1.8               # between the jaw tips' inner faces (paper)
  clamp_force: {default: 25000, max: 60000}   # N
lidars:
  - {name: arm, link: tele, origin: {xyz: [1.57, -0.245, -0.07], rpy: [0, 2.88, 0]},
     beams: 16, range: [0.1, 100.0], vertical_fov: [-0.2618, 0.2618], rate: 10}
  - {name: cabin_left, link: cabin, origin: {xyz: [0.85, 0.97, 1.75], rpy: [0, 0.5, 0]},
     beams: 16, range: [0.1, 100.0], vertical_fov: [-0.2618, 0.2618], rate: 10}
  - {name: cabin_right, link: cabin, origin: {xyz: [0.85, -0.47, 1.75], rpy: [0, 0.5, 0]},
     beams: 16, range: [0.1, 100.0], vertical_fov: [-0.2618, 0.2618], rate: 10}
# Flat ground beside the chassis within easy reach, where stones are turned over.
flipping_zone: {center: [0.0, 3.5], size: [1.5, 1.0], yaw: 0.0}
