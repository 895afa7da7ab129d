"""Planning campaigns: many runs (problems x planner settings x validation settings x
seeds, randomized queries), each isolated in its own process, on a local pool or Ray,
recorded in an OMPL-schema SQLite database, with reports.

Modules: :mod:`~foliation.campaign.spec` (campaign files), :mod:`~foliation.campaign.checks`
(every problem x planner setting, before any run), :mod:`~foliation.campaign.engine`
(tasks, isolated runs, the driver), :mod:`~foliation.campaign.external` (planners outside
foliation, such as HPP, in their own environment), :mod:`~foliation.campaign.memory` (a
run's own peak memory), :mod:`~foliation.campaign.executors` (local pool, Ray),
:mod:`~foliation.campaign.database` (the results), :mod:`~foliation.campaign.report`
(plots and tables).

Example:
    >>> from foliation.campaign import load_campaign, run_campaign, LocalExecutor  # doctest: +SKIP
    >>> c = load_campaign("examples/campaign.yaml")  # doctest: +SKIP
    >>> run_campaign(c, "results.db", LocalExecutor(2))  # doctest: +SKIP
"""

from foliation.campaign.checks import check_runs
from foliation.campaign.engine import Task, run_campaign
from foliation.campaign.executors import LocalExecutor, RayExecutor
from foliation.campaign.spec import Campaign, load_campaign, parse_campaign

__all__ = ["Campaign", "load_campaign", "parse_campaign", "check_runs", "Task", "run_campaign",
           "LocalExecutor", "RayExecutor"]
