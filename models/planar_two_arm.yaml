# Planar two-arm example (docs/examples.md, 'Planar example'): the object both translates and rotates, so
# every method can be checked against its closed form.  (x, z, θ) with θ about +y.
name: planar_two_arm
description: Planar two-arm transport with rotation, object-MC conditions, massless connections
space: planar
gravity: 9.81
object: {name: object, mass: 10.0, inertia: 0.2, pose: [0.5, 0.4, 0.0]}
contacts:
  # planar 3R arms (joints about +y); arm2's base is turned half a turn about z to face arm1
  - name: arm1
    arm: {urdf: urdf/planar_3r.urdf, frame: contact, q_guess: [-1.9, 2.0, -0.1]}
  - name: arm2
    arm: {urdf: urdf/planar_3r.urdf, frame: contact, base: {xyz: [1.0, 0.0, 0.0], rpy: [0.0, 0.0, 3.141592653589793]},
          tool_offset: {rpy: [0.0, 0.0, 3.141592653589793]}, q_guess: [-1.9, 2.0, -0.1]}
leader: arm1
elastic:
  kind: connections
  connections:
    - {contact: arm1, offset: [-0.15, 0.0], angle: 0.0, stiffness: [20.0e3, 20.0e3, 200.0], damping: [50.0, 50.0, 0.5]}
    - {contact: arm2, offset: [0.15, 0.0], angle: 0.0, stiffness: [15.0e3, 15.0e3, 150.0], damping: [50.0, 50.0, 0.5]}
conditions: object
damping: false
dt: 0.001
phases:
  - name: gripping            # object held at its unloaded pose; arm2 squeezes and carries half the weight
    kind: gripping
    t_end: 1.0
    trajectory: {x: 0.5, z: 0.4, ry: 0.0}
    forces:
      arm2: {frame: object, x: {kind: smoothstep, start: -10.0, end: -60.0}, z: 49.05, ry: 0.0}
  - name: transport           # translate by (0.1, 0.15) m and rotate by 0.4 rad
    kind: motion
    t_end: 3.0
    trajectory:
      x: {kind: smoothstep, start: 0.5, end: 0.6}
      z: {kind: smoothstep, start: 0.4, end: 0.55}
      ry: {kind: smoothstep, start: 0.0, end: 0.4}
    forces:
      arm2: {frame: object, x: -60.0, z: 49.05, ry: 0.0}
