"""Problem files (strict, versioned YAML), path files (JSON) and bundled examples."""

from foliation.inputs import MAX_ERRORS
from foliation.planners.problem import Problem
from foliation.problems.check import CheckResult, check_path
from foliation.problems.pathfile import (
    PATH_SCHEMA,
    path_document,
    path_from_document,
    read_path_file,
    write_path_file,
)
from foliation.problems.problem import (
    SCHEMA_VERSION,
    PlannerSettings,
    ProblemSpec,
    ValidationSettings,
    bundled_examples,
    dump_problem,
    load_problem,
    parse_problem,
    resolve_problem,
)
from foliation.problems.sections import ProblemFile, problem_json_schema, validate_document

__all__ = [
    "MAX_ERRORS",
    "PATH_SCHEMA",
    "SCHEMA_VERSION",
    "CheckResult",
    "PlannerSettings",
    "Problem",
    "ProblemFile",
    "ProblemSpec",
    "ValidationSettings",
    "bundled_examples",
    "check_path",
    "dump_problem",
    "load_problem",
    "parse_problem",
    "path_document",
    "path_from_document",
    "problem_json_schema",
    "read_path_file",
    "resolve_problem",
    "validate_document",
    "write_path_file",
]
