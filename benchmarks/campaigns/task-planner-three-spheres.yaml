# ur3-three-spheres alone, both planners, 20 seeds (the second table of
# benchmarks/results/task-planner.md):
#
#   foliation campaign run benchmarks/campaigns/task-planner-three-spheres.yaml -o tp3.db --jobs 2
#   foliation campaign report tp3.db -o benchmarks/results/campaign-task-planner-three-spheres
schema: 1
name: task-planner-three-spheres
problems:
  - problem: ur3-three-spheres
    time_limit: 60
planners:
  - {name: manipulation-rrt, planner: manipulation-rrt, time_limit: 60}
  - {name: states-path-finder, planner: states-path-finder, time_limit: 60}
validations:
  - {method: certified}
seeds: {start: 1, count: 20}
budget: {setup_s: 60, grace_s: 10}
