schema: 1
name: ball-on-table
description: >-
  A UR5 with a gripper moves a ball on a table whose contact polygon lies exactly on its
  collision box: the ball rests the factory's contact gap above it.
models:
  - name: ur5
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur5_gripper.srdf
  - {name: pokeball, urdf: package://foliation/scenes/pokeball.urdf, srdf: package://foliation/scenes/pokeball.srdf,
     root_joint: freeflyer, kind: object}
  - {name: table, urdf: table.urdf, srdf: table.srdf, kind: environment}
bounds:
  pokeball/root_joint: [0.1, 0.6, -0.35, 0.35, 0.1, 1, -1.0001, 1.0001, -1.0001, 1.0001,
                        -1.0001, 1.0001, -1.0001, 1.0001]
factory:
  grippers: [ur5/gripper]
  handles: [pokeball/handle]
  environment_contacts: [table/top]
initial: [0, -1.57, 1.57, 0, 0, 0, 0.3, -0.15, 0.225, 0, 0, 0, 1]
goals:
  - {object: pokeball, position: [0.4, 0.15]}
project_initial: free
planner: {name: manipulation-rrt, time_limit: 30, clock: cpu}
