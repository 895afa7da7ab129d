schema: 1
name: ur5-tray
description: >-
  The UR5 carries a tray kept level at 30 cm (motion planning on a constraint manifold).

  The UR5 of ur5-obstacles carries a tray: along the whole path its tool frame
  ur5/tool0 keeps its z axis vertical, pointing up, at height z = 0.3 m (a
  transformation constraint on rows z, rx, ry, the rotation about the vertical and the
  horizontal position being free), from one side of the wall to the other.
models:
  - name: ur5
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_joint_limited_robot.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur5_joint_limited_robot.srdf
  - {name: obstacles, urdf: package://foliation/scenes/obstacles.urdf, kind: environment}
  - {name: table, urdf: package://foliation/scenes/table.urdf, kind: environment}
  - {name: wall, urdf: package://foliation/scenes/wall.urdf, kind: environment}
constraints:
  tray:                       # tool0 at z = 0.3 with its z axis vertical, up
    type: transformation
    frame1: world
    frame2: ur5/tool0
    target: [0, 0, 0.3, 0, 0, 0, 1]
    mask: [0, 0, 1, 1, 1, 0]  # z, rx, ry
path_constraints: [tray]
initial: [1.672742, -2.3177, -1.310196, -1.084493, -1.570796, 2.77447]
goals:
  - [-1.379631, -1.345407, -2.61215, -0.754832, -1.570796, -2.203233]
planner: {name: birrt, time_limit: 30, clock: cpu}
validation: {method: certified}
optimization: {shortcut_iterations: 50}
