schema: 1
name: ur5-obstacles
description: >-
  A UR5 moves its arm to the other side of a wall, between two pillars (motion planning).

  The motion planning exercise of the HPP course: a UR5 moves its arm from one side of a
  wall to the other, between two pillars, above a table.
models:
  - name: ur5
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_joint_limited_robot.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur5_joint_limited_robot.srdf
  - {name: obstacles, urdf: package://foliation/scenes/obstacles.urdf, kind: environment}
  - {name: table, urdf: package://foliation/scenes/table.urdf, kind: environment}
  - {name: wall, urdf: package://foliation/scenes/wall.urdf, kind: environment}
initial: [0.2, -1.57, -1.8, 0, 0.8, 0]
goals:
  - [1.57, -1.57, -1.8, 0, 0.8, 0]
planner: {name: birrt, time_limit: 30, clock: cpu}
validation: {method: certified}
optimization: {shortcut_iterations: 50}
