schema: 1
name: nested-floating-unbounded
description: >-
  A free-flyer carried by a revolute joint, its translation left unbounded: no finite
  speed bound exists for what the revolute joint carries.
models:
  - {name: robot, urdf: nested_floating.urdf, root_joint: anchor, kind: robot}
  - {name: spokes, urdf: spokes.urdf, kind: environment}
initial: {robot/turn: 0.5}
goals:
  - {robot/turn: -0.5}
planner: {name: birrt, time_limit: 5, clock: cpu}
validation: {method: certified}
