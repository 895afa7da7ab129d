# The task-level planner (states-path-finder) beside the Manipulation RRT on the
# long-horizon problems: ur3-three-spheres (three spheres moved around a cycle, eight
# changes of state) and construction-set-assembly (two arms put both spheres on the
# cylinder's magnets, the goal given as constraints), and on ur3-spheres (the swap), 20
# seeds, CPU budgets below. Run with
#
#   foliation campaign run benchmarks/campaigns/task-planner.yaml -o task-planner.db --jobs 2
#   foliation campaign report task-planner.db -o benchmarks/results/campaign-task-planner
#
# Both planners run on the same problem files, certified validation, default settings.
schema: 1
name: task-planner
problems:
  - problem: ur3-three-spheres
    time_limit: 60
  - problem: construction-set-assembly
    time_limit: 90
  - problem: ur3-spheres
    time_limit: 60
planners:
  - {name: manipulation-rrt, planner: manipulation-rrt, time_limit: 60}
  - {name: states-path-finder, planner: states-path-finder, time_limit: 60}
validations:
  - {method: certified}
seeds: {start: 1, count: 20}
budget: {setup_s: 60, grace_s: 10}
