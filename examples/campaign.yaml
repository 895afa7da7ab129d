# A small planning campaign: 2 problems x 2 planner settings x 3 seeds, one of the
# problems with randomized object positions.
#
#   foliation campaign run examples/campaign.yaml -o results.db --jobs 2
#   foliation campaign report results.db -o report/
schema: 1
name: example
problems:
  - ur5-obstacles
  - problem: grasp-ball-factory
    name: grasp-ball-random
    randomize:
      initial: {pokeball/root_joint: {x: [0.2, 0.35], y: [-0.2, 0.2]}}
      goal: {pokeball/root_joint: {x: [0.2, 0.35], y: [-0.2, 0.2]}}
      attempts: 20
planners:
  - {name: default, time_limit: 10}
  - {name: no-optimization, time_limit: 10, optimize: false}
validations:
  - {method: discretized, step: 0.05}
seeds: {start: 0, count: 3}
budget: {setup_s: 30, grace_s: 5}
