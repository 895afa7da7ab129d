# 50 randomized grasp-ball queries: ball start and goal drawn on the table from each
# seed, each query checked valid before planning (invalid_query after 20 draws).
#
#   foliation campaign run benchmarks/campaigns/randomized-grasp-ball.yaml -o grasp50.db --jobs 2 --store-paths
schema: 1
name: randomized-grasp-ball
problems:
  - problem: grasp-ball-factory
    name: grasp-ball-random
    randomize:
      initial: {pokeball/root_joint: {x: [0.2, 0.35], y: [-0.2, 0.2]}}
      goal: {pokeball/root_joint: {x: [0.2, 0.35], y: [-0.2, 0.2]}}
      attempts: 20
planners:
  - {name: default, time_limit: 20}
validations:
  - {method: certified}
seeds: {start: 0, count: 50}
check_paths: true
