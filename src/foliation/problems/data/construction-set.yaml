schema: 1
name: construction-set
description: >-
  HPP's construction-set benchmark: two UR3 arms put two spheres on a cylinder's magnets.

  HPP's construction-set benchmark: two UR3 arms with grippers (r0 at x = -0.25, r1 at
  x = 0.25 turned by pi about z) put two spheres on the magnets at both ends of a cylinder
  and leave the assembly on the ground. The graph is generated from the arms' grippers,
  the magnets of cylinder0 (magnet0 holds only sphere0's magnet, magnet1 only sphere1's)
  and the objects' handles; placements are given: z = 0.025, level (constant), x, y and
  yaw free (parameterizable), preplacement at z = 0.075. The goal is HPP's configuration.
models:
  - name: r0
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf
    placement: [-0.25, 0, 0, 0, 0, 0, 1]
  - name: r1
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf
    placement: [0.25, 0, 0, 0, 0, 1, 0]
  - {name: sphere0, urdf: package://foliation/scenes/construction_set/sphere.urdf,
     srdf: package://foliation/scenes/construction_set/sphere.srdf, root_joint: freeflyer, kind: object}
  - {name: sphere1, urdf: package://foliation/scenes/construction_set/sphere.urdf,
     srdf: package://foliation/scenes/construction_set/sphere.srdf, root_joint: freeflyer, kind: object}
  - {name: cylinder0, urdf: package://foliation/scenes/construction_set/cylinder_08.urdf,
     srdf: package://foliation/scenes/construction_set/cylinder_08.srdf, root_joint: freeflyer, kind: object}
  - {name: cylinder1, urdf: package://foliation/scenes/construction_set/cylinder_08.urdf,
     srdf: package://foliation/scenes/construction_set/cylinder_08.srdf, root_joint: freeflyer, kind: object}
  - {name: ground, urdf: package://foliation/scenes/construction_set/ground.urdf,
     srdf: package://foliation/scenes/construction_set/ground.srdf, kind: environment}
bounds:
  r0/shoulder_pan_joint: [-3.141592653589793, 4]
  r0/shoulder_lift_joint: [-3.141592653589793, 0]
  r0/elbow_joint: [-2.6, 2.6]
  r1/shoulder_pan_joint: [-3.141592653589793, 4]
  r1/shoulder_lift_joint: [-3.141592653589793, 0]
  r1/elbow_joint: [-2.6, 2.6]
  sphere0/root_joint: [-1, 1, -1, 1, -0.1, 1]
  sphere1/root_joint: [-1, 1, -1, 1, -0.1, 1]
  cylinder0/root_joint: [-1, 1, -1, 1, -0.1, 1]
  cylinder1/root_joint: [-1, 1, -1, 1, -0.1, 1]
solver: {error_threshold: 1.0e-4}
constraints:
  place_sphere0:
    {type: transformation, frame1: world, frame2: sphere0/root_joint,
     target: [0, 0, 0.025, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
  place_sphere0/complement:
    {type: transformation, frame1: world, frame2: sphere0/root_joint,
     target: [0, 0, 0.025, 0, 0, 0, 1], mask: [1, 1, 0, 0, 0, 1], constant_rhs: false}
  preplace_sphere0:
    {type: transformation, frame1: world, frame2: sphere0/root_joint,
     target: [0, 0, 0.075, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
  place_sphere1:
    {type: transformation, frame1: world, frame2: sphere1/root_joint,
     target: [0, 0, 0.025, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
  place_sphere1/complement:
    {type: transformation, frame1: world, frame2: sphere1/root_joint,
     target: [0, 0, 0.025, 0, 0, 0, 1], mask: [1, 1, 0, 0, 0, 1], constant_rhs: false}
  preplace_sphere1:
    {type: transformation, frame1: world, frame2: sphere1/root_joint,
     target: [0, 0, 0.075, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
  place_cylinder0:
    {type: transformation, frame1: world, frame2: cylinder0/root_joint,
     target: [0, 0, 0.025, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
  place_cylinder0/complement:
    {type: transformation, frame1: world, frame2: cylinder0/root_joint,
     target: [0, 0, 0.025, 0, 0, 0, 1], mask: [1, 1, 0, 0, 0, 1], constant_rhs: false}
  preplace_cylinder0:
    {type: transformation, frame1: world, frame2: cylinder0/root_joint,
     target: [0, 0, 0.075, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
  place_cylinder1:
    {type: transformation, frame1: world, frame2: cylinder1/root_joint,
     target: [0, 0, 0.025, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
  place_cylinder1/complement:
    {type: transformation, frame1: world, frame2: cylinder1/root_joint,
     target: [0, 0, 0.025, 0, 0, 0, 1], mask: [1, 1, 0, 0, 0, 1], constant_rhs: false}
  preplace_cylinder1:
    {type: transformation, frame1: world, frame2: cylinder1/root_joint,
     target: [0, 0, 0.075, 0, 0, 0, 1], mask: [0, 0, 1, 1, 1, 0]}
factory:
  grippers: [r0/gripper, r1/gripper, cylinder0/magnet0, cylinder0/magnet1]
  handles: [sphere0/handle, sphere0/magnet, sphere1/handle, sphere1/magnet,
            cylinder0/handle, cylinder1/handle]
  environment_contacts: []
  possible_grasps:
    r0/gripper: [sphere0/handle, sphere1/handle, cylinder0/handle, cylinder1/handle]
    r1/gripper: [sphere0/handle, sphere1/handle, cylinder0/handle, cylinder1/handle]
    cylinder0/magnet0: [sphere0/magnet]
    cylinder0/magnet1: [sphere1/magnet]
  placements:
    sphere0: {placement: [place_sphere0], complement: [place_sphere0/complement],
              preplacement: [preplace_sphere0], support: [ground]}
    sphere1: {placement: [place_sphere1], complement: [place_sphere1/complement],
              preplacement: [preplace_sphere1], support: [ground]}
    cylinder0: {placement: [place_cylinder0], complement: [place_cylinder0/complement],
              preplacement: [preplace_cylinder0], support: [ground]}
    cylinder1: {placement: [place_cylinder1], complement: [place_cylinder1/complement],
              preplacement: [preplace_cylinder1], support: [ground]}
  # 2 cm between the bodies of different models, dropped between a gripper and what it
  # grasps and between a resting object and the ground (HPP's SecurityMargins)
  security_margins: {default: 0.02}
  projector: {name: progressive, step: 0.05}
initial: [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0,
          0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0,
          0, -0.08, 0.025, 0, 0, 0, 1, -0.05, -0.16, 0.025, 0, 0, 0, 1,
          0.45, -0.16, 0.025, 0, 0, 0, 1, 0.5, -0.08, 0.025, 0, 0, 0, 1]
goals:
  - [0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0,
     0.5235987755982988, -1.5707963267948966, 1.5707963267948966, 0, 0, 0,
     -0.0620214, -0.15, 0.025, 0.7071067811865476, 0, -0.7071067811865476, 0,
     0.0620214, -0.15, 0.025, 0.7071067811865476, 0, 0.7071067811865476, 0,
     0, -0.15, 0.025, 0, 0, 0, 1, 0.5, -0.08, 0.025, 0, 0, 0, 1]
planner: {name: manipulation-rrt, time_limit: 60, clock: cpu}
validation: {method: certified}
