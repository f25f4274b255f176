# Showcase: two Franka Emika Pandas (7-DOF, redundant) and a UR5 carry a box.  The contacts are
# 120° apart around the box (as in spatial_three_arm.yaml); the box is squeezed, then lifted
# 0.1 m, shifted (0.05, 0.05) m and turned 0.5 rad about z.  The Pandas start with their wrist
# (joint 7) at -2.6 rad, 0.3 rad inside its lower limit -2.8973 rad; the turn rolls their
# flanges further that way.  The posture-nearest inverse kinematics of ocp.arms takes most of the
# roll on joint 7 and leaves its range (to about -3.01 and -3.24 rad); ocp.ik_qp's limited
# inverse kinematics slows joint 7 down inside its limit's margin (a barrier over 5 % of its
# range) and stops it 0.075-0.086 rad short of the limit, rolling with joints 1, 3 and 5 instead
# (the Panda's seventh degree of freedom); `ocp solve` (book or collocation) writes those joints.
# Position (x, y, z) and orientation as a rotation vector (rx, ry, rz); forces/moments in the
# object frame.
#
# Simulation: `ocp simulate models/two_panda_ur5.yaml DIR --kp 2000 --kd 90` (default tolerance
# 1e-3): the joints, the nodes and the box stay within 3e-6 rad or m of the nominal (the joint
# rates and accelerations are continuous where the wrists slow down before their limit).
#
# `forces: distributed` in place of `coordinated` shares the load by one proxsuite QP per output
# sample (see docs/method.md, "Load distribution"); with these limits no bound is active and the
# result is the coordinated one, benchmarks/distribution.py tightens the UR5's torque limit.
name: two_panda_ur5
description: Two Pandas and a UR5 carry a box through a lift and a 0.5 rad turn that drives the Panda wrists towards their limits
space: spatial
gravity: 9.81
object: {name: box, mass: 6.0, inertia: [0.05, 0.08, 0.10], pose: [0.5, 0.0, 0.8, 0.0, 0.0, 0.0]}
contacts:
  # the leader: a UR5 on a 0.6 m pedestal, 0.6 m out from the box along +x, tool at the box
  - name: ur5
    arm: {urdf: urdf/ur5.urdf, frame: contact, base: {xyz: [1.1, 0.0, 0.6], rpy: [0.0, 0.0, 0.0]},
          tool_offset: {rpy: [0.0, 1.5707963267948966, 0.0]}, q_guess: [2.84, -1.09, 2.26, 1.98, -1.27, -1.57]}
  # two Pandas on the floor (z = 0), 0.35 m out from their contacts, facing the box; the flange
  # approaches its contact 45° below the horizontal (a Panda cannot point its flange
  # horizontally forward this low within joint 6's range); at the posture q_guess each flange
  # sits on its contact
  - name: panda_left
    arm: {urdf: urdf/panda.urdf, frame: contact,
          base: {xyz: [0.2500000000000001, 0.43301270189221935, 0.0], rpy: [0.0, 0.0, 5.235987755982988]},
          tool_offset: {rpy: [-2.427272559669712, -0.361594538072146, 1.416589679443309]},
          q_guess: [0.0, -0.683, 0.0, -1.98, 0.0, 2.083, -2.6]}
  - name: panda_right
    arm: {urdf: urdf/panda.urdf, frame: contact,
          base: {xyz: [0.2500000000000001, -0.43301270189221935, 0.0], rpy: [0.0, 0.0, 1.0471975511965979]},
          tool_offset: {rpy: [2.4272725596697122, -0.36159453807214703, -2.499774986622896]},
          q_guess: [0.0, -0.683, 0.0, -1.98, 0.0, 2.083, -2.6]}
leader: ur5
elastic:
  kind: connections
  connections:
    - {contact: ur5, offset: [0.15, 0.0, 0.0], angle: [0.0, 0.0, 0.0],
       stiffness: [2.0e4, 2.0e4, 2.0e4, 300.0, 300.0, 300.0], damping: [60.0, 60.0, 60.0, 0.8, 0.8, 0.8]}
    - {contact: panda_left, offset: [-0.075, 0.1299038105676658, 0.0], angle: [0.0, 0.0, 0.0],
       stiffness: [1.5e4, 1.5e4, 1.5e4, 250.0, 250.0, 250.0], damping: [60.0, 60.0, 60.0, 0.8, 0.8, 0.8]}
    - {contact: panda_right, offset: [-0.075, -0.1299038105676658, 0.0], angle: [0.0, 0.0, 0.0],
       stiffness: [1.5e4, 1.5e4, 1.5e4, 250.0, 250.0, 250.0], damping: [60.0, 60.0, 60.0, 0.8, 0.8, 0.8]}
conditions: object
damping: false
dt: 0.004
phases:
  - name: gripping            # squeeze inwards from 5 N to 40 N; each Panda carries a third of the weight
    kind: gripping
    t_end: 1.0
    trajectory: {x: 0.5, y: 0.0, z: 0.8, rx: 0.0, ry: 0.0, rz: 0.0}
    forces:
      panda_left:
        frame: object
        x: {kind: smoothstep, start: 2.5, end: 20.0}
        y: {kind: smoothstep, start: -4.330127018922193, end: -34.64101615137754}
        z: 19.62
      panda_right:
        frame: object
        x: {kind: smoothstep, start: 2.5, end: 20.0}
        y: {kind: smoothstep, start: 4.330127018922193, end: 34.64101615137754}
        z: 19.62
  - name: transport           # lift 0.1 m, shift (0.05, 0.05) m, turn 0.5 rad about z
    kind: motion
    t_end: 4.0
    trajectory:
      x: {kind: smoothstep, start: 0.5, end: 0.55}
      y: {kind: smoothstep, start: 0.0, end: 0.05}
      z: {kind: smoothstep, start: 0.8, end: 0.9}
      rz: {kind: smoothstep, start: 0.0, end: 0.5}
    forces: coordinated
