# Spatial three-arm example: three contacts 120° apart around a box-like object, which is
# squeezed, then lifted, shifted and turned about a tilted axis.  Position (x, y, z) and
# orientation as a rotation vector (rx, ry, rz); forces/moments in the object frame.
name: spatial_three_arm
description: Spatial three-arm transport with rotation, object-MC conditions, massless connections
space: spatial
gravity: 9.81
object: {name: object, mass: 6.0, inertia: [0.05, 0.08, 0.10], pose: [0.5, 0.0, 0.5, 0.0, 0.0, 0.0]}
contacts:
  # three UR5s on 0.3 m pedestals, 0.6 m out from the object along their contact directions,
  # tools pointing at the object; every joint stays inside its URDF limits along the nominal
  - name: arm1
    arm: {urdf: urdf/ur5.urdf, frame: contact, base: {xyz: [1.1, 0.0, 0.3], rpy: [0.0, 0.0, 0.0]},
          tool_offset: {rpy: [0.0, 1.5707963267948966, 0.0]}, q_guess: [2.84, -1.09, 2.26, 1.98, -1.27, -1.57]}
  - name: arm2
    arm: {urdf: urdf/ur5.urdf, frame: contact, base: {xyz: [0.2, 0.5196152422706632, 0.3], rpy: [0.0, 0.0, 2.0943951023931953]},
          tool_offset: {rpy: [-1.5707963267948966, -0.5235987755982989, -1.5707963267948966]}, q_guess: [2.84, -1.09, 2.26, 1.98, -1.27, -1.57]}
  - name: arm3
    arm: {urdf: urdf/ur5.urdf, frame: contact, base: {xyz: [0.2, -0.5196152422706632, 0.3], rpy: [0.0, 0.0, 4.1887902047863905]},
          tool_offset: {rpy: [1.5707963267948966, -0.5235987755982989, 1.5707963267948966]}, q_guess: [2.84, -1.09, 2.26, 1.98, -1.27, -1.57]}
leader: arm1
elastic:
  kind: connections
  connections:
    - {contact: arm1, offset: [0.15, 0.0, 0.0], angle: [0.0, 0.0, 0.0],
       stiffness: [2.0e4, 2.0e4, 2.0e4, 300.0, 300.0, 300.0], damping: [60.0, 60.0, 60.0, 0.8, 0.8, 0.8]}
    - {contact: arm2, offset: [-0.075, 0.1299038105676658, 0.0], angle: [0.0, 0.0, 0.0],
       stiffness: [1.5e4, 1.5e4, 1.5e4, 250.0, 250.0, 250.0], damping: [60.0, 60.0, 60.0, 0.8, 0.8, 0.8]}
    - {contact: arm3, offset: [-0.075, -0.1299038105676658, 0.0], angle: [0.0, 0.0, 0.0],
       stiffness: [1.5e4, 1.5e4, 1.5e4, 250.0, 250.0, 250.0], damping: [60.0, 60.0, 60.0, 0.8, 0.8, 0.8]}
conditions: object
damping: false
dt: 0.002
phases:
  - name: gripping            # squeeze inwards from 5 N to 40 N; each follower carries a third of the weight
    kind: gripping
    t_end: 1.0
    trajectory: {x: 0.5, y: 0.0, z: 0.5, rx: 0.0, ry: 0.0, rz: 0.0}
    forces:
      arm2:
        frame: object
        x: {kind: smoothstep, start: 2.5, end: 20.0}
        y: {kind: smoothstep, start: -4.330127018922193, end: -34.64101615137754}
        z: 19.62
      arm3:
        frame: object
        x: {kind: smoothstep, start: 2.5, end: 20.0}
        y: {kind: smoothstep, start: 4.330127018922193, end: 34.64101615137754}
        z: 19.62
  - name: transport           # lift 0.15 m, shift (0.1, 0.05) m, turn 0.5 rad about z and 0.2 rad about x
    kind: motion
    t_end: 3.0
    trajectory:
      x: {kind: smoothstep, start: 0.5, end: 0.6}
      y: {kind: smoothstep, start: 0.0, end: 0.05}
      z: {kind: smoothstep, start: 0.5, end: 0.65}
      rx: {kind: smoothstep, start: 0.0, end: 0.2}
      rz: {kind: smoothstep, start: 0.0, end: 0.5}
    forces: coordinated
