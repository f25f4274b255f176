# The book's example (section 5.4.5) gripped by positions from a support: the object rests on a
# support through the gripping phase (object.support), both contacts are prescribed in the world
# frame (phases[0].positions) and their forces follow from their Newton rows; the support carries
# the rest.  The leader rises by c_p⁻¹(G_0 + F_s) = 345.25 N / 20 kN/m = 17.2625 mm and the follower
# presses 10 mm, so that at the end of gripping the support carries nothing (F_e0 = G_0) and the
# object is released to Stage 1 in equilibrium.  Statics at the start: (217) (y_0 = 0, y_c known).
# Numbers: docs/examples.md, 'Book example gripped by positions'.
name: book_positions
description: Book example 5.4.5 gripped by prescribed positions from a support, object-MC conditions
space: line
gravity: 9.81
object: {name: object, mass: 25.0, pose: [0.200], support: true}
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
damping: false
dt: 0.001
phases:
  - name: gripping          # on the support: both contacts positioned, the support carries G_0 − F_e0
    kind: gripping
    t_end: 1.0
    trajectory: {z: 0.200}
    forces: {}
    positions:
      arm1: {z: {kind: smoothstep, start: 0.150, end: 0.1672625}}
      arm2: {z: {kind: smoothstep, start: 0.250, end: 0.240}}
  - name: lifting           # released: Stage 1 carries the end-of-gripping state (237), (238)
    kind: motion
    t_end: 2.0
    trajectory: {z: {kind: smoothstep, start: 0.200, end: 0.300}}
    forces: coordinated
