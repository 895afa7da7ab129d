# foliation's side of benchmarks/compare.py as a campaign: the problems and validation
# settings of compare.py's SETTINGS, CPU budgets of its --quick mode, 5 seeds.
# (compare-hpp.yaml runs both sides, HPP as an external planner, in one database.)
#
#   foliation campaign run benchmarks/campaigns/compare-ours.yaml -o compare.db --jobs 2
#   foliation campaign report compare.db -o benchmarks/results/compare-campaign
schema: 1
name: compare-ours
problems: [ur5-obstacles, grasp-ball, grasp-ball-factory, grasp-ball-in-box]
planners:
  - {name: default, time_limit: 30, clock: cpu}
validations:
  - {method: certified}
  - {method: discretized, step: 0.05}
seeds: {start: 1, count: 5}
budget: {setup_s: 60, grace_s: 10}
