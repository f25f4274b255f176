# The book's example (models/book_linear.yaml) with hardening pads: each connection's spring
# force is c δ + k3 δ³ (docs/elements.md, 'The hardening connection').  With k3 = 1e8 N/m³ the
# pads carry the gripping force with about a third less deformation than the linear springs.
name: book_hardening
description: Book example 5.4.5 with hardening (cubic) pads, object-MC conditions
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
  kind: hardening
  connections:
    - {contact: arm1, stiffness: 20.0e3, cubic: 1.0e8, damping: 500.0, offset: -0.05}    # c_p, k3, d_p, s1
    - {contact: arm2, stiffness: 10.0e3, cubic: 1.0e8, damping: 1000.0, offset: 0.05}    # c_k, k3, d_k, s3
conditions: object
damping: false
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
