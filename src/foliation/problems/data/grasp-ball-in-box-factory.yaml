schema: 1
name: grasp-ball-in-box-factory
description: >-
  The harder HPP course practical, its constraint graph generated from the SRDF files.

  The harder HPP course practical with a generated constraint graph: the ball starts
  inside an open box (8 cm cube, 2 mm walls) and must be taken from above. The factory
  makes the pregrasp, grasp-while-placed and preplacement waypoints; the handle's
  clearance is raised here so that the pregrasp backs the gripper off 10 cm (0.03 + 0.07),
  and the preplacement lifts the ball 10 cm, as in the course's exercise 2.1.
models:
  - name: ur5
    urdf: package://example-robot-data/robots/ur_description/urdf/ur5_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur5_gripper.srdf
  - {name: pokeball, urdf: package://foliation/scenes/pokeball.urdf, srdf: package://foliation/scenes/pokeball.srdf,
     root_joint: freeflyer, kind: object}
  - {name: ground, urdf: package://foliation/scenes/ground.urdf, srdf: package://foliation/scenes/ground.srdf, kind: environment}
  - {name: box, urdf: package://foliation/scenes/open_box.urdf, kind: environment}
bounds:
  pokeball/root_joint: [-0.4, 0.4, -0.4, 0.4, -0.1, 2, -1.0001, 1.0001, -1.0001, 1.0001,
                        -1.0001, 1.0001, -1.0001, 1.0001]
factory:
  grippers: [ur5/gripper]
  handles: [pokeball/handle]
  environment_contacts: [ground/surface]
  semantics:
    handles:
      - {name: pokeball/handle, clearance: 0.07}
  preplacement_distance: 0.1
  projector: {name: progressive, step: 0.1}
initial: [0, -1.57, 1.57, 0, 0, 0, 0.3, 0, 0.025, 0, 0, 0, 1]
goals:
  - [0, -1.57, 1.57, 0, 0, 0, 0.3, 0.2, 0.025, 0, 0, 0, 1]
project_initial: free
project_goals: free
planner: {name: manipulation-rrt, time_limit: 120, clock: cpu}
validation: {method: certified}
optimization: {shortcut_iterations: 0}
