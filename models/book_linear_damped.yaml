# The book's example (Zivanovic & Vukobratovic, section 5.4.5, Fig. 26): three nodes on a
# vertical line.  arm1 (leader, below) -- spring c_p / damper d_p -- object -- spring c_k /
# damper d_k -- arm2 (follower, above).  Massless connections.  Numbers: docs/examples.md, 'Book example'.
name: book_linear_damped
description: Book example 5.4.5, object-MC conditions, damping in the nominal
space: line
gravity: 9.81
object: {name: object, mass: 25.0, pose: [0.200]}
contacts:
  - name: arm1
    pose: [0.150]
    arm: {urdf: urdf/prismatic_1dof.urdf, frame: contact}
  - name: arm2
    pose: [0.250]
    arm: {urdf: urdf/prismatic_1dof.urdf, frame: contact}
leader: arm1
elastic:
  kind: connections
  connections:
    - {contact: arm1, stiffness: 20.0e3, damping: 500.0, offset: -0.05}    # c_p, d_p, s1
    - {contact: arm2, stiffness: 10.0e3, damping: 1000.0, offset: 0.05}    # c_k, d_k, s3
conditions: object
damping: true
dt: 0.0005
phases:
  - name: gripping          # object held; F_c2 by eq. (268), F0 = -20 N, Fs = -100 N
    kind: gripping
    t_end: 1.0
    trajectory: {z: 0.200}
    forces:
      arm2: {z: {kind: exponential, base: -20.0, end: -100.0}}
  - name: lifting           # Y2 from Y2s = 0.2 to Y2d = 0.3 by the septic smoothstep
    kind: motion
    t_end: 2.0
    trajectory: {z: {kind: smoothstep, start: 0.200, end: 0.300}}
    forces:
      arm2: {z: -100.0}
  - name: motion            # Y2 = Y2d + A_y sin(2π(t − T_d)/T_y), F_c2 = Fs + A_f sin(2π(t − T_d)/T_f)
    kind: motion
    t_end: 4.0
    trajectory: {z: {kind: sine, offset: 0.300, amplitude: 0.02, period: 1.0}}
    forces:
      arm2: {z: {kind: sine, offset: -100.0, amplitude: 10.0, period: 0.5}}
