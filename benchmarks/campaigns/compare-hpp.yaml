# benchmarks/compare.py's comparison as a campaign: foliation and HPP 9.0.2 side by side
# on the problems, validation settings and CPU budgets of compare.py's SETTINGS (the
# budgets of its --quick mode), 3 seeds. The HPP side is a planner of the campaign with
# an `external` section: each run is a fresh process of benchmarks/hpp/hpp_solve.py in
# HPP's own virtual environment ($FOLIATION_HPP_VENV, else ~/.cache/foliation/hpp-venv),
# made once by
#
#   bash benchmarks/hpp/setup_hpp.sh
#
# then
#
#   foliation campaign run benchmarks/campaigns/compare-hpp.yaml -o compare-hpp.db --jobs 2
#   foliation campaign report compare-hpp.db -o benchmarks/results/campaign-compare-hpp
#
# Both sides' robot joint-space length, object travel and changes of state are measured
# by one function (foliation's path_metrics): ours on the solution's waypoints, HPP's on
# the 4001 samples of its final path (--check-samples), as compare.py does. The solution
# length column is each planner's own length (not comparable across the two sides).
#
# Validations: certified (ours) runs against HPP's Dichotomy, discretized against HPP's
# Discretized with the same step. Not carried over from compare.py: its HPP variant
# without the gripper-ball collision pairs (an unsound bracket) and its ur3-spheres rows
# with the projector step 0.01 (ur3-spheres runs with our file's 0.1 on both sides).
# HPP draws from srand(seed) and srand(0) is srand(1): seeds start at 1.
schema: 1
name: compare-hpp
problems:
  - problem: grasp-ball-factory
    planners: [foliation, hpp]
    time_limit: 10
  - problem: grasp-ball-in-box-factory
    planners: [foliation, hpp]
    validations: [{method: discretized, step: 0.01}, {method: certified}]
    time_limit: 20
  - problem: grasp-ball
    planners: [foliation, hpp]
    time_limit: 10
  - problem: grasp-ball-in-box
    planners: [foliation, hpp]
    validations: [{method: discretized, step: 0.01}]
    time_limit: 20
  - problem: ur3-spheres
    planners: [foliation, hpp]
    validations: [{method: certified}]
    time_limit: 20
  - problem: ur5-obstacles
    planners: [foliation, hpp, foliation-diffusing, hpp-diffusing]
    time_limit: 5
planners:
  - {name: foliation, time_limit: 10}
  - {name: foliation-diffusing, planner: diffusing, time_limit: 5}
  - name: hpp
    time_limit: 10
    external: &hpp
      script: ../hpp/hpp_solve.py
      solves:
        ur5-obstacles: [birrt, diffusing]
        grasp-ball: [manipulation]
        grasp-ball-in-box: [manipulation]
        grasp-ball-factory: [manipulation]
        grasp-ball-in-box-factory: [manipulation]
        ur3-spheres: [manipulation]
      validations: {certified: dichotomy, discretized: discretized}
      args: [--check-samples, "4001"]
      problem_args: {ur3-spheres: [--projector-step, "0.1"]}
      setup: bash benchmarks/hpp/setup_hpp.sh
  - {name: hpp-diffusing, planner: diffusing, time_limit: 5, external: *hpp}
validations:
  - {method: certified}
  - {method: discretized, step: 0.05}
seeds: {start: 1, count: 3}
budget: {setup_s: 60, grace_s: 10}
