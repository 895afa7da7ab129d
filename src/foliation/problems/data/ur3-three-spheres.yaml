schema: 1
name: ur3-three-spheres
description: >-
  A long-horizon task: a UR3 moves three spheres around a cycle (eight changes of state).

  A long-horizon task: a UR3 with a gripper moves three spheres of the construction set
  around a cycle (sphere0 to where sphere1 lies, sphere1 to where sphere2 lies, sphere2 to
  where sphere0 lies), so one of them must first be put down somewhere else: eight
  changes of state. Models, placements and graph as in ur3-spheres, with a third sphere.
models:
  - name: ur3
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf
  - {name: sphere0, urdf: package://foliation/scenes/construction_set/sphere.urdf,
     srdf: package://foliation/scenes/construction_set/sphere.srdf, root_joint: freeflyer, kind: object}
  - {name: sphere1, urdf: package://foliation/scenes/construction_set/sphere.urdf,
     srdf: package://foliation/scenes/construction_set/sphere.srdf, root_joint: freeflyer, kind: object}
  - {name: sphere2, urdf: package://foliation/scenes/construction_set/sphere.urdf,
     srdf: package://foliation/scenes/construction_set/sphere.srdf, root_joint: freeflyer, kind: object}
  - {name: ground, urdf: package://foliation/scenes/construction_set/ground.urdf,
     srdf: package://foliation/scenes/construction_set/ground.srdf, kind: environment}
bounds:
  ur3/shoulder_pan_joint: [-3.141592653589793, 4]
  ur3/shoulder_lift_joint: [-3.141592653589793, 0]
  ur3/elbow_joint: [-2.6, 2.6]
  sphere0/root_joint: [-1, 1, -1, 1, -0.1, 1]
  sphere1/root_joint: [-1, 1, -1, 1, -0.1, 1]
  sphere2/root_joint: [-1, 1, -1, 1, -0.1, 1]
constraints:
  place_sphere0:
    {type: transformation, frame1: world, frame2: sphere0/root_joint,
     target: [0, 0, 0.02, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
  place_sphere0/complement:
    {type: transformation, frame1: world, frame2: sphere0/root_joint,
     target: [0, 0, 0.02, 0, 0, 0, 1], mask: [1, 1, 0, 0, 0, 1], constant_rhs: false}
  preplace_sphere0:
    {type: transformation, frame1: world, frame2: sphere0/root_joint,
     target: [0, 0, 0.1, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
  place_sphere1:
    {type: transformation, frame1: world, frame2: sphere1/root_joint,
     target: [0, 0, 0.02, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
  place_sphere1/complement:
    {type: transformation, frame1: world, frame2: sphere1/root_joint,
     target: [0, 0, 0.02, 0, 0, 0, 1], mask: [1, 1, 0, 0, 0, 1], constant_rhs: false}
  preplace_sphere1:
    {type: transformation, frame1: world, frame2: sphere1/root_joint,
     target: [0, 0, 0.1, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
  place_sphere2:
    {type: transformation, frame1: world, frame2: sphere2/root_joint,
     target: [0, 0, 0.02, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
  place_sphere2/complement:
    {type: transformation, frame1: world, frame2: sphere2/root_joint,
     target: [0, 0, 0.02, 0, 0, 0, 1], mask: [1, 1, 0, 0, 0, 1], constant_rhs: false}
  preplace_sphere2:
    {type: transformation, frame1: world, frame2: sphere2/root_joint,
     target: [0, 0, 0.1, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
factory:
  grippers: [ur3/gripper]
  handles: [sphere0/handle, sphere1/handle, sphere2/handle]
  environment_contacts: []
  semantics:
    handles:
      - {name: sphere0/handle, mask: [1, 1, 1, 0, 1, 1]}
      - {name: sphere1/handle, mask: [1, 1, 1, 0, 1, 1]}
      - {name: sphere2/handle, mask: [1, 1, 1, 0, 1, 1]}
  placements:
    sphere0: {placement: [place_sphere0], complement: [place_sphere0/complement],
              preplacement: [preplace_sphere0]}
    sphere1: {placement: [place_sphere1], complement: [place_sphere1/complement],
              preplacement: [preplace_sphere1]}
    sphere2: {placement: [place_sphere2], complement: [place_sphere2/complement],
              preplacement: [preplace_sphere2]}
  projector: {name: progressive, step: 0.1}
initial: [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0,
          0.2, 0, 0.02, 0, 0, 0, 1, 0.3, 0, 0.02, 0, 0, 0, 1, 0.25, 0.1, 0.02, 0, 0, 0, 1]
goals:
  - [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0,
     0.3, 0, 0.02, 0, 0, 0, 1, 0.25, 0.1, 0.02, 0, 0, 0, 1, 0.2, 0, 0.02, 0, 0, 0, 1]
planner: {name: manipulation-rrt, time_limit: 120, clock: cpu}
validation: {method: certified}
optimization: {shortcut_iterations: 0}
