schema: 1
name: grasp-ball
description: >-
  The HPP course practical: a UR5 grasps a ball and puts it down 20 cm away (graph by hand).

  The HPP course practical: a UR5 with a gripper grasps a ball lying on the ground and puts
  it down 20 cm away (constraint graph written by hand, as in the course).
models:
  - name: ur5
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur5_gripper.srdf
  - {name: pokeball, urdf: package://foliation/scenes/pokeball.urdf, root_joint: freeflyer, kind: object}
  - {name: ground, urdf: package://foliation/scenes/ground.urdf, kind: environment}
bounds:
  pokeball/root_joint: [-0.4, 0.4, -0.4, 0.4, -0.1, 2, -1.0001, 1.0001, -1.0001, 1.0001,
                        -1.0001, 1.0001, -1.0001, 1.0001]
constraints:
  grasp:                      # the ball in the frame of the wrist's last joint
    type: transformation
    frame1: ur5/wrist_3_joint
    frame2: pokeball/root_joint
    target: [0, 0.137, 0, 0.5, 0.5, -0.5, 0.5]
  placement:                  # on the ground, level
    type: transformation
    frame1: world
    frame2: pokeball/root_joint
    target: [0, 0, 0.025, 0, 0, 0, 1]
    mask: [0, 0, 1, 1, 1, 0]
  placement/complement:       # where on the ground: one leaf per (x, y, yaw)
    type: transformation
    frame1: world
    frame2: pokeball/root_joint
    target: [0, 0, 0.025, 0, 0, 0, 1]
    mask: [1, 1, 0, 0, 0, 1]
    constant_rhs: false
graph:
  projector: {name: progressive, step: 0.1}
  states:
    - {name: grasp, constraints: [grasp]}
    - {name: placement, constraints: [placement]}
  transitions:
    - {name: transit, from: placement, to: placement, containing: placement,
       constraints: [placement/complement]}
    - {name: grasp-ball, from: placement, to: grasp, containing: placement,
       constraints: [placement/complement]}
    - {name: transfer, from: grasp, to: grasp, containing: grasp}
    - {name: release-ball, from: grasp, to: placement, containing: grasp}
initial: [0, -1.57, 1.57, 0, 0, 0, 0.3, 0, 0.025, 0, 0, 0, 1]
goals:
  - [0, -1.57, 1.57, 0, 0, 0, 0.3, 0.2, 0.025, 0, 0, 0, 1]
project_initial: placement
project_goals: placement
planner: {name: manipulation-rrt, time_limit: 30, clock: cpu}
validation: {method: certified}
optimization: {shortcut_iterations: 30}
