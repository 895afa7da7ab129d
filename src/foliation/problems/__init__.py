"""Problem files (strict, versioned YAML), path files (JSON) and bundled examples.

The names below are loaded on first use, so that importing one module of the package (the
problem files, say) does not load the others (path files, the path checker).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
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

_LAZY = {
    "MAX_ERRORS": "foliation.inputs",
    "PATH_SCHEMA": "foliation.problems.pathfile",
    "SCHEMA_VERSION": "foliation.problems.problem",
    "CheckResult": "foliation.problems.check",
    "PlannerSettings": "foliation.problems.problem",
    "Problem": "foliation.planners.problem",
    "ProblemFile": "foliation.problems.sections",
    "ProblemSpec": "foliation.problems.problem",
    "ValidationSettings": "foliation.problems.problem",
    "bundled_examples": "foliation.problems.problem",
    "check_path": "foliation.problems.check",
    "dump_problem": "foliation.problems.problem",
    "load_problem": "foliation.problems.problem",
    "parse_problem": "foliation.problems.problem",
    "path_document": "foliation.problems.pathfile",
    "path_from_document": "foliation.problems.pathfile",
    "problem_json_schema": "foliation.problems.sections",
    "read_path_file": "foliation.problems.pathfile",
    "resolve_problem": "foliation.problems.problem",
    "validate_document": "foliation.problems.sections",
    "write_path_file": "foliation.problems.pathfile",
}
"""Name -> the module that defines it (imported on first use)."""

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


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'foliation.problems' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
