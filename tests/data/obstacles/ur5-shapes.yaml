schema: 1
name: ur5-shapes
description: >-
  A UR5 swings its arm between obstacles declared in the problem file: a box table, a
  sphere, a cylinder, a capsule, a point cloud (an octree) and a mesh.
models:
  - name: ur5
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_joint_limited_robot.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur5_joint_limited_robot.srdf
obstacles:
  - {name: table, box: [1.4, 1.4, 0.04], pose: [0, 0, -0.03, 0, 0, 0, 1], contact_surfaces: [top]}
  - {name: ball, sphere: 0.08, pose: [-0.45, -0.35, 0.75, 0, 0, 0, 1], color: [0.9, 0.2, 0.2, 1]}
  - {name: post, cylinder: [0.04, 0.6], pose: [0.4, 0.3, 0.3, 0, 0, 0, 1]}
  - {name: bar, capsule: [0.03, 0.5], pose: [-0.3, 0.45, 0.3, 0, 0, 0, 1]}
  - {name: scan, point_cloud: scan.npy, resolution: 0.02, color: [0.2, 0.5, 0.9, 1]}
  - {name: pyramid, mesh: pyramid.stl, scale: [1.5, 1.5, 1.5], pose: [0.35, -0.35, -0.01, 0, 0, 0, 1]}
initial: [0.2, -1.57, -1.8, 0, 0.8, 0]
goals:
  - [1.57, -1.57, -1.8, 0, 0.8, 0]
planner: {name: birrt, time_limit: 20, clock: cpu}
validation: {method: certified}
optimization: {shortcut_iterations: 20, partial_shortcut_iterations: 10}
