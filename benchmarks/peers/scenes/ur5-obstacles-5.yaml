schema: 1
name: ur5-obstacles-5
description: 'A UR5 moves its arm to the other side of a wall, between two pillars (motion planning).

  The motion planning exercise of the HPP course: a UR5 moves its arm from one side of a wall to the other,
  between two pillars, above a table. Plus 5 random boxes (benchmarks/peers/scenes.py), at least 0.03
  m from the robot at the initial and goal configurations.'
models:
- {name: ur5, urdf: 'package://example-robot-data/robots/ur_description/urdf/ur5_joint_limited_robot.urdf',
  srdf: 'package://example-robot-data/robots/ur_description/srdf/ur5_joint_limited_robot.srdf'}
- {name: obstacles, urdf: 'package://foliation/scenes/obstacles.urdf', kind: environment}
- {name: table, urdf: 'package://foliation/scenes/table.urdf', kind: environment}
- {name: wall, urdf: 'package://foliation/scenes/wall.urdf', kind: environment}
initial: [0.2, -1.57, -1.8, 0, 0.8, 0]
goals:
- [1.57, -1.57, -1.8, 0, 0.8, 0]
planner: {name: birrt, time_limit: 30, clock: cpu}
validation: {method: certified}
optimization: {shortcut_iterations: 50}
obstacles:
- name: box_00
  box: [0.091, 0.0616, 0.0433]
  pose: [0.1006, -0.2396, 0.9128, 0.6018802281751746, 0.43713902335923954, -0.32481925586141525, -0.5840737249782484]
- name: box_01
  box: [0.1053, 0.0402, 0.1086]
  pose: [-0.0344, -0.2679, 0.1757, -0.4233796212937678, -0.24605021623288692, 0.32020781666863435, 0.8109722199367877]
- name: box_02
  box: [0.0423, 0.0499, 0.0936]
  pose: [-0.4778, -0.4233, 0.3837, -0.5770034446183488, -0.7153184318013561, -0.35522480800132056, 0.17088563954947636]
- name: box_03
  box: [0.0951, 0.0711, 0.0508]
  pose: [-0.6742, -0.1083, 0.3102, -0.3605087120201957, -0.07146650279559807, 0.4322692260570723, 0.8234496485758714]
- name: box_04
  box: [0.0857, 0.0657, 0.0875]
  pose: [-0.3518, 0.285, 0.8903, 0.44073663632675036, 0.5925551444358478, 0.5446057805624063, 0.3975351078584201]
