schema: 1
name: handover
description: 'Two UR5 arms with grippers, 1.2 m apart, hand a bar over in the air: arm a holds it by one
  end, arm b takes it by the other. The ground is out of reach: the bar can only change hands through
  the state where both grippers hold it (two full-mask handles).'
models:
- {name: a, urdf: 'package://example-robot-data/robots/ur_description/urdf/ur5_gripper.urdf', srdf: 'package://example-robot-data/robots/ur_description/srdf/ur5_gripper.srdf'}
- name: b
  urdf: package://example-robot-data/robots/ur_description/urdf/ur5_gripper.urdf
  srdf: package://example-robot-data/robots/ur_description/srdf/ur5_gripper.srdf
  placement: [1.2, 0, 0, 0, 0, 1, 0]
- {name: bar, urdf: bar.urdf, srdf: bar.srdf, root_joint: freeflyer, kind: object}
- name: ground
  urdf: package://foliation/scenes/ground.urdf
  srdf: package://foliation/scenes/ground.srdf
  kind: environment
  placement: [0.6, 0, -1.0, 0, 0, 0, 1]
bounds:
  bar/root_joint: [-0.1, 1.3, -0.4, 0.4, -1.1, 1.5, -1.0001, 1.0001, -1.0001, 1.0001, -1.0001, 1.0001,
    -1.0001, 1.0001]
factory:
  grippers: [a/gripper, b/gripper]
  handles: [bar/left, bar/right]
  environment_contacts: [ground/surface]
  preplacement_distance: 0.05
  projector: {name: progressive, step: 0.1}
initial: [-0.269489, -1.767806, 1.558943, -1.361945, -1.570794, 2.872102, 0.0, -1.57, 1.57, 0.0, 0.0,
  0.0, 0.55, 0.0, 0.45, 0, 0, 0, 1]
project_initial: a/gripper grasps bar/left
planner: {name: manipulation-rrt, time_limit: 60, clock: cpu}
validation: {method: certified}
optimization: {shortcut_iterations: 0}
goal_state: b/gripper grasps bar/right
