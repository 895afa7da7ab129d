schema: 1
name: grasp-ball-in-box
description: >-
  The harder HPP course practical: the ball is taken out of an open box (graph by hand).

  The harder HPP course practical: the ball starts inside an open box (8 cm cube, 2 mm
  walls) and must be taken from above; the five-state graph of the course's exercise 2.1.
models:
  - name: ur5
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur5_gripper.srdf
  - {name: pokeball, urdf: package://foliation/scenes/pokeball.urdf, root_joint: freeflyer, kind: object}
  - {name: ground, urdf: package://foliation/scenes/ground.urdf, kind: environment}
  - {name: box, urdf: package://foliation/scenes/open_box.urdf, kind: environment}
bounds:
  pokeball/root_joint: [-0.4, 0.4, -0.4, 0.4, -0.1, 2, -1.0001, 1.0001, -1.0001, 1.0001,
                        -1.0001, 1.0001, -1.0001, 1.0001]
constraints:
  grasp:                      # the ball in the frame of the wrist's last joint
    type: transformation
    frame1: ur5/wrist_3_joint
    frame2: pokeball/root_joint
    target: [0, 0.137, 0, 0.5, 0.5, -0.5, 0.5]
  gripperAboveBall:           # the gripper backed off 10 cm along its approach axis
    type: transformation
    frame1: ur5/wrist_3_joint
    frame2: pokeball/root_joint
    target: [0, 0.237, 0, 0.5, 0.5, -0.5, 0.5]
    explicit: false
  ballAboveGround:            # the ball 12.5 cm above the ground, level
    type: transformation
    frame1: world
    frame2: pokeball/root_joint
    target: [0, 0, 0.125, 0, 0, 0, 1]
    mask: [0, 0, 1, 1, 1, 0]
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
    - {name: grasp-placement, constraints: [grasp, placement]}
    - {name: gripper-above-ball, constraints: [placement, gripperAboveBall]}
    - {name: ball-above-ground, constraints: [grasp, ballAboveGround]}
    - {name: placement, constraints: [placement]}
    - {name: grasp, constraints: [grasp]}
  transitions:
    - {name: transit, from: placement, to: placement, containing: placement,
       constraints: [placement/complement]}
    - {name: approach-ball, from: placement, to: gripper-above-ball, containing: placement,
       constraints: [placement/complement]}
    - {name: move-gripper-away, from: gripper-above-ball, to: placement, containing: placement,
       constraints: [placement/complement]}
    - {name: grasp-ball, from: gripper-above-ball, to: grasp-placement, containing: placement,
       constraints: [placement/complement]}
    - {name: move-gripper-up, from: grasp-placement, to: gripper-above-ball, containing: placement,
       constraints: [placement/complement]}
    - {name: take-ball-up, from: grasp-placement, to: ball-above-ground, containing: grasp}
    - {name: put-ball-down, from: ball-above-ground, to: grasp-placement, containing: grasp}
    - {name: take-ball-away, from: ball-above-ground, to: grasp, containing: grasp}
    - {name: approach-ground, from: grasp, to: ball-above-ground, containing: grasp}
    - {name: transfer, from: grasp, to: grasp, containing: grasp}
initial: [0, -1.57, 1.57, 0, 0, 0, 0.3, 0, 0.025, 0, 0, 0, 1]
goals:
  - [0, -1.57, 1.57, 0, 0, 0, 0.3, 0.2, 0.025, 0, 0, 0, 1]
project_initial: placement
project_goals: placement
planner: {name: manipulation-rrt, time_limit: 60, clock: cpu}
validation: {method: certified}
optimization: {shortcut_iterations: 30}
