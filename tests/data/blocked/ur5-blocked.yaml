schema: 1
name: ur5-blocked
description: >-
  A UR5 whose joints are all but locked except the shoulder pan, which would have to swing
  the wrist through a box: no path joins the start and the goal, so a planner runs until
  its time limit (for tests of budgets and time-outs).
models:
  - name: ur5
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_joint_limited_robot.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur5_joint_limited_robot.srdf
obstacles:
  # where ur5/wrist_1_link is with the shoulder pan at 0.9
  - {name: block, box: [0.08, 0.08, 0.08], pose: [-0.24993, -0.28898, 0.42534, 0, 0, 0, 1]}
bounds:
  ur5/shoulder_pan_joint: [0.1, 1.7]
  ur5/shoulder_lift_joint: [-1.58, -1.56]
  ur5/elbow_joint: [-1.81, -1.79]
  ur5/wrist_1_joint: [-0.01, 0.01]
  ur5/wrist_2_joint: [0.79, 0.81]
  ur5/wrist_3_joint: [-0.01, 0.01]
initial: [0.2, -1.57, -1.8, 0, 0.8, 0]
goals:
  - [1.57, -1.57, -1.8, 0, 0.8, 0]
planner: {name: birrt, time_limit: 100, clock: wall}
validation: {method: discretized, step: 0.05}
