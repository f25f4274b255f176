# The book example (docs/examples.md, 'Book example') written as a lab would measure it: the poses
# below are the absolute coordinates at t = 0, gripped under gravity with F_c2(0) = 2 F0 = -40 N
# (268), not the unloaded ones.  With reference: loaded the tool derives the unloaded state by the
# statics (222) with the object's displacement zero (y_0 = 0): Y1 = 0.15, Y2 = 0.2, Y3 = 0.25 m,
# and the nominal is book_linear.yaml's (docs/method.md, 'The unloaded state from a measured, loaded one').
name: book_loaded
description: Book example 5.4.5 from measured, loaded poses (reference loaded), damping neglected
space: line
gravity: 9.81
reference: loaded
object: {name: object, mass: 25.0, pose: [0.200]}
contacts:
  - name: arm1               # Y1 = Y2 - s1 + F_c1/c_p, F_c1 = m g - F_c2 = 285.25 N
    pose: [0.1642625]
    arm: {urdf: urdf/prismatic_1dof.urdf, frame: contact}
  - name: arm2               # Y3 = Y2 + s3 + F_c2/c_k
    pose: [0.246]
    arm: {urdf: urdf/prismatic_1dof.urdf, frame: contact}
leader: arm1
elastic:
  kind: connections
  connections:               # offsets: the measured (loaded) placements relative to the object
    - {contact: arm1, stiffness: 20.0e3, damping: 500.0, offset: -0.0357375}
    - {contact: arm2, stiffness: 10.0e3, damping: 1000.0, offset: 0.046}
conditions: object
damping: false
dt: 0.0005
phases:
  - name: gripping
    kind: gripping
    t_end: 1.0
    trajectory: {z: 0.200}
    forces:
      arm2: {z: {kind: exponential, base: -20.0, end: -100.0}}
  - name: lifting
    kind: motion
    t_end: 2.0
    trajectory: {z: {kind: smoothstep, start: 0.200, end: 0.300}}
    forces:
      arm2: {z: -100.0}
  - name: motion
    kind: motion
    t_end: 4.0
    trajectory: {z: {kind: sine, offset: 0.300, amplitude: 0.02, period: 1.0}}
    forces:
      arm2: {z: {kind: sine, offset: -100.0, amplitude: 10.0, period: 0.5}}
