schema: 1
name: nested-prismatic
description: >-
  A revolute joint carries a prismatic joint whose URDF travel is [0, 0.1] m, widened here
  to [0, 1.5] m. The tip must swing from one side of a 0.5 mm thick plate to the other:
  the direct motion (slide out at 1.2 m) goes through the plate, so the tip has to be
  pulled in below 0.58 m to pass the plate's inner edge.
models:
  - {name: robot, urdf: nested_prismatic.urdf, root_joint: anchor, kind: robot}
  - {name: plate, urdf: plate.urdf, kind: environment}
bounds:
  robot/slide: [0, 1.5]
initial: {robot/turn: -0.6, robot/slide: 1.2}
goals:
  - {robot/turn: 0.6, robot/slide: 1.2}
planner: {name: birrt, time_limit: 10, clock: cpu}
validation: {method: certified}
optimization: {shortcut_iterations: 20}
