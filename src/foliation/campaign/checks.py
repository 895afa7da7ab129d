"""What a campaign's runs need, checked for every problem before any run starts.

A campaign file can be well formed and still ask a problem for what it cannot do: a
planner the problem is not solved by (bi-RRT on a problem with a constraint graph), the
Manipulation RRT's probabilities on a problem without a graph, randomized joints or
coordinates the problem does not have, an external solver on a problem it does not solve
or with a planner or validation it does not have, an external solver whose interpreter
is missing. :func:`check_runs` reads every problem file (and, for randomized problems,
loads the models) and raises one :class:`~foliation.errors.CampaignFileError` listing
every such error, each naming the campaign file and the key, with close matches; the
runs would otherwise each fail alike, one by one.
"""

from __future__ import annotations

from foliation.campaign.spec import COORDINATES, Campaign, PlannerEntry, ProblemEntry
from foliation.errors import CampaignFileError, FoliationError, UnknownNameError, close_matches

__all__ = ["check_runs"]


def _did_you_mean(name: str, valid) -> str:
    hint = close_matches(name, valid)
    return f"; did you mean {hint[0]!r}?" if hint else ""


class _Errors:
    def __init__(self, campaign: Campaign):
        self.file = str(campaign.source) if campaign.source is not None else None
        self.found: list[CampaignFileError] = []
        self.seen: set[tuple] = set()

    def add(self, key_path: tuple, message: str) -> None:
        if (key_path, message) not in self.seen:  # one per key, not one per problem
            self.seen.add((key_path, message))
            self.found.append(CampaignFileError(message, file=self.file, key_path=key_path))


def check_runs(campaign: Campaign) -> None:
    """Check every problem x planner setting of ``campaign`` (module docstring).

    Raises:
        CampaignFileError: every error found, each naming the file and the key.
        ProblemFileError: a problem file of the campaign is malformed.
    """
    from foliation.problems.problem import load_problem, resolve_problem

    errors = _Errors(campaign)
    index = {pl.name: j for j, pl in enumerate(campaign.planners)}
    for j, pl in enumerate(campaign.planners):
        if pl.external is not None:
            _check_external_setting(pl, j, errors)
    for i, p in enumerate(campaign.problems):
        spec = load_problem(resolve_problem(p.problem))
        for pl in campaign.planners_of(p):
            j = index[pl.name]
            if pl.external is None:
                _check_ours(p, i, spec, pl, j, errors)
            else:
                _check_external(campaign, p, i, pl, j, errors)
        if p.randomize is not None:
            _check_randomized(p, i, spec, errors)
    if errors.found:
        raise CampaignFileError.many(errors.found)


def _check_ours(p: ProblemEntry, i: int, spec, pl: PlannerEntry, j: int, errors: _Errors) -> None:
    from foliation.manipulation.planner import ManipulationProblem
    from foliation.planners.problem import PlanningProblem

    valid = ManipulationProblem.planners if spec.is_manipulation else PlanningProblem.planners
    kind = "with a constraint graph" if spec.is_manipulation else "without a constraint graph"
    name = pl.planner or spec.planner.name or valid[0]
    if name not in valid:
        errors.add(("planners", j, "planner"),
                   f"problem {p.label!r} ({kind}) is solved by {', '.join(valid)}, not {name!r}"
                   + (_did_you_mean(name, valid) or f"; leave {pl.name!r} out of problems[{i}].planners"))
    for key in ("leaf_sampling", "local_targets"):
        if getattr(pl, key) is not None and name != "manipulation-rrt":
            errors.add(("planners", j, key), f"{key} is a setting of the Manipulation RRT; problem "
                       f"{p.label!r} is solved by {name}")


def _check_external_setting(pl: PlannerEntry, j: int, errors: _Errors) -> None:
    """What does not depend on the problem: the interpreter, the clock, the options."""
    from foliation.campaign.external import interpreter

    ext = pl.external
    assert ext is not None
    python, where = interpreter(ext)
    if not python.is_file():
        how = f"; make it with `{ext.setup}`" if ext.setup else ""
        errors.add(("planners", j, "external", "python"),
                   f"the external solver of planner setting {pl.name!r} needs its Python interpreter "
                   f"{python} (from {where}), which does not exist{how}, or name another with "
                   f"external.python or $FOLIATION_HPP_VENV")
    if pl.clock != "cpu":
        errors.add(("planners", j, "clock"), "an external solver's time limit counts CPU time: expected cpu")
    for key in ("max_iterations", "leaf_sampling", "local_targets"):
        if getattr(pl, key) is not None:
            errors.add(("planners", j, key), f"{key} is a setting of foliation's planners, not of an "
                       "external solver (pass its own options in external.args)")
    for name in ext.problem_args:
        if name not in ext.solves:
            errors.add(("planners", j, "external", "problem_args", name),
                       f"{name!r} is not among the problems the solver solves ({', '.join(ext.solves)})"
                       f"{_did_you_mean(name, ext.solves)}")


def _check_external(campaign: Campaign, p: ProblemEntry, i: int, pl: PlannerEntry, j: int,
                    errors: _Errors) -> None:
    from foliation.campaign.external import problem_name

    ext = pl.external
    assert ext is not None
    name = problem_name(p.problem)
    if name not in ext.solves:
        errors.add(("planners", j, "external", "solves"),
                   f"the external solver of {pl.name!r} does not solve problem {name!r} (it solves "
                   f"{', '.join(ext.solves)})"
                   + (_did_you_mean(name, ext.solves)
                      or f"; leave {pl.name!r} out of problems[{i}].planners"))
        return
    planners = ext.solves[name]
    if pl.planner is not None and pl.planner not in planners:
        errors.add(("planners", j, "planner"),
                   f"the external solver of {pl.name!r} solves problem {name!r} with {', '.join(planners)}, "
                   f"not {pl.planner!r}{_did_you_mean(pl.planner, planners)}")
    if p.randomize is not None:
        errors.add(("problems", i, "randomize"),
                   f"randomized queries are drawn by foliation's runs: the external solver of "
                   f"{pl.name!r} cannot take them; leave {pl.name!r} out of problems[{i}].planners")
    for v in campaign.validations_of(p):
        if v.method not in ext.validations:
            errors.add(("planners", j, "external", "validations"),
                       f"no validation of the external solver is given for {v.method!r} "
                       f"(problem {p.label!r}); expected a key {v.method}")


def _check_randomized(p: ProblemEntry, i: int, spec, errors: _Errors) -> None:
    rz = p.randomize
    assert rz is not None
    try:
        _, space = spec.build_space()
    except FoliationError:
        return  # the runs record the problem's own error
    for key, ranges in (("initial", rz.initial), ("goal", rz.goal)):
        for joint, coords in ranges.items():
            at = ("problems", i, "randomize", key, joint)
            try:
                ji = space.joint(joint)
            except UnknownNameError as exc:
                errors.add(at, str(exc))
                continue
            for c in coords:
                if (c == "q" and ji.nq != 1) or (c != "q" and ji.nq < 3):
                    errors.add((*at, c), f"coordinate {c!r} of joint {joint} ({ji.type}, nq {ji.nq}): "
                               "x, y, z are for free-flyer and planar joints, q for one-dof joints")
                assert c in COORDINATES
