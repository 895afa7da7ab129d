schema: 1
name: ball-on-box
description: >-
  A UR5 with a gripper and a ball lying on a box obstacle declared in the problem file: the
  factory places the ball on the box's top face (floor/top).
models:
  - name: ur5
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur5_gripper.srdf
  - {name: pokeball, urdf: package://foliation/scenes/pokeball.urdf, srdf: package://foliation/scenes/pokeball.srdf,
     root_joint: freeflyer, kind: object}
obstacles:
  - {name: floor, box: [2.0, 2.0, 0.02], pose: [0, 0, -0.01, 0, 0, 0, 1], contact_surfaces: [top]}
bounds:
  pokeball/root_joint: [-0.4, 0.4, -0.4, 0.4, -0.1, 2, -1.0001, 1.0001, -1.0001, 1.0001,
                        -1.0001, 1.0001, -1.0001, 1.0001]
factory:
  grippers: [ur5/gripper]
  handles: [pokeball/handle]
  environment_contacts: [floor/top]
initial: [0, -1.57, 1.57, 0, 0, 0, 0.3, 0, 0.025, 0, 0, 0, 1]
goals:
  - [0, -1.57, 1.57, 0, 0, 0, 0.3, 0.2, 0.025, 0, 0, 0, 1]
project_initial: free
project_goals: free
planner: {name: manipulation-rrt, time_limit: 30, clock: cpu}
validation: {method: certified}
optimization: {shortcut_iterations: 0}
