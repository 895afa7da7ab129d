schema: 1
name: grasp-ball-factory
description: >-
  The HPP course practical, its constraint graph generated from the SRDF files.

  The HPP course practical with a generated constraint graph: a UR5 with a gripper grasps
  a ball lying on the ground and puts it down 20 cm away. Grasp, pregrasp, placement and
  preplacement come from the gripper, the ball's handle and contact surface and the
  ground's contact surface in the SRDF files.
models:
  - name: ur5
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur5_gripper.srdf
  - {name: pokeball, urdf: package://foliation/scenes/pokeball.urdf, srdf: package://foliation/scenes/pokeball.srdf,
     root_joint: freeflyer, kind: object}
  - {name: ground, urdf: package://foliation/scenes/ground.urdf, srdf: package://foliation/scenes/ground.srdf, kind: environment}
bounds:
  pokeball/root_joint: [-0.4, 0.4, -0.4, 0.4, -0.1, 2, -1.0001, 1.0001, -1.0001, 1.0001,
                        -1.0001, 1.0001, -1.0001, 1.0001]
factory:
  grippers: [ur5/gripper]
  handles: [pokeball/handle]
  environment_contacts: [ground/surface]
  preplacement_distance: 0.05
  projector: {name: progressive, step: 0.1}
initial: [0, -1.57, 1.57, 0, 0, 0, 0.3, 0, 0.025, 0, 0, 0, 1]
goals:
  - [0, -1.57, 1.57, 0, 0, 0, 0.3, 0.2, 0.025, 0, 0, 0, 1]
project_initial: free
project_goals: free
planner: {name: manipulation-rrt, time_limit: 60, clock: cpu}
validation: {method: certified}
optimization: {shortcut_iterations: 0}
