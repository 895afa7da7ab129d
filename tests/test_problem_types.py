"""The typed sections of problem files: strict types, every error at once, the JSON Schema."""

from __future__ import annotations

import json
import math
from pathlib import Path

import jsonschema
import pytest
import yaml

from foliation.cli.main import main
from foliation.errors import ProblemFileError
from foliation.fileio import load_yaml
from foliation.problems import (
    MAX_ERRORS,
    bundled_examples,
    dump_problem,
    load_problem,
    parse_problem,
    problem_json_schema,
    sections,
)

DATA = Path(__file__).parent / "data"
SHIPPED_SCHEMA = Path(sections.__file__).parent / "data" / "problem.schema.json"


def _doc(name: str = "ur5-obstacles") -> dict:
    path = bundled_examples()[name]
    doc = load_yaml(path.read_text(), path, ProblemFileError)
    for m in doc["models"]:  # absolute, so that the document loads from a temporary folder
        if "://" not in m["urdf"]:
            m["urdf"] = str(path.parent / m["urdf"])
    return doc


def _errors(doc: dict, tmp_path: Path) -> ProblemFileError:
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(ProblemFileError) as e:
        load_problem(p)
    return e.value


def test_five_errors_are_reported_together(tmp_path):
    doc = _doc()
    doc["models"][0]["rootjoint"] = "anchor"            # unknown key
    doc["initial"][1] = "x"                             # not a number
    doc["planner"] = {"name": "birt"}                   # unknown planner
    doc["validation"] = {"step": -1}                    # not positive
    doc["optimization"] = {"shortcut_iterations": 1.5}  # not an integer
    exc = _errors(doc, tmp_path)
    file = str((tmp_path / "p.yaml").resolve())
    got = {(e.key_path, e.message) for e in exc.errors}
    assert got == {
        (("models", 0), "unknown key 'rootjoint'; did you mean 'root_joint'?"),
        (("initial", 1), "expected a number, got 'x'"),
        (("planner", "name"), "expected one of birrt, diffusing, prm, manipulation-rrt, states-path-finder, "
                              "got 'birt'; "
                              "did you mean 'birrt'?"),
        (("validation", "step"), "expected a number >= 0.0001, got -1"),
        (("optimization", "shortcut_iterations"), "expected an integer, got 1.5"),
    }
    assert all(e.file == file for e in exc.errors)
    lines = str(exc).splitlines()
    assert len(lines) == 5 and all(line.startswith(f"{file}: ") for line in lines)
    assert f"{file}: models[0]: unknown key 'rootjoint'" in lines[0]


@pytest.mark.parametrize("key_path, value, message", [
    (("optimization", "shortcut_iterations"), "5", "expected an integer, got '5'"),
    (("planner", "time_limit"), "5", "expected a number, got '5'"),
    (("planner", "time_limit"), True, "expected a number, got true"),
    (("schema",), 1.0, "expected an integer, got 1.0"),
    (("schema",), True, "expected an integer, got true"),
    (("schema",), "1", "expected an integer, got '1'"),
    (("schema",), 2, "unsupported schema version 2; this version of foliation reads schema 1"),
    (("constraints", "c", "constant_rhs"), "false", "expected true or false, got 'false'"),
    (("constraints", "c", "constant_rhs"), 0, "expected true or false, got 0"),
    (("constraints", "c", "target"), [0, 0, 0, 0, 0, 0, math.nan], "expected a finite number, got .nan"),
    (("validation", "min_clearance"), math.inf, "expected a finite number, got .inf"),
    (("name",), 5, "expected a string, got 5"),
    (("planner", "name"), ["birrt"],
     "expected one of birrt, diffusing, prm, manipulation-rrt, states-path-finder, got ['birrt']"),
])
def test_no_coercion(tmp_path, key_path, value, message):
    doc = _doc()
    doc["constraints"] = {"c": {"type": "position", "frame2": "ur5/tool0"}}
    node = doc
    for k in key_path[:-1]:
        node = node.setdefault(k, {})
    node[key_path[-1]] = value
    exc = _errors(doc, tmp_path)
    found = {(e.key_path, e.message) for e in exc.errors}
    assert any(k[:len(key_path)] == key_path and m == message for k, m in found), found


def test_at_most_max_errors_listed(tmp_path):
    doc = _doc()
    doc["initial"] = ["x"] * (MAX_ERRORS + 5)
    exc = _errors(doc, tmp_path)
    assert len(exc.errors) == MAX_ERRORS and exc.more == 5
    assert str(exc).splitlines()[-1].endswith("... and 5 more error(s)")


def test_build_errors_are_collected_too(tmp_path):
    doc = _doc()
    doc["bounds"] = {"ur5/shoulder_pan_jont": [-1, 1], "ur5/elbow_joint": [1, -1]}
    doc["goals"].append({"ur5/wrist_1_jont": 0.0})
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(ProblemFileError) as e:
        load_problem(p).build()
    paths = [x.key_path for x in e.value.errors]
    assert sorted(paths) == [("bounds", "ur5/elbow_joint"), ("bounds", "ur5/shoulder_pan_jont")]
    assert any("did you mean 'ur5/shoulder_pan_joint'" in x.message for x in e.value.errors)


def test_yaml_numbers_and_duplicate_keys(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(_doc()).replace("validation:\n", "validation:\n  min_clearance: 1e-4\n", 1))
    assert load_problem(p).validation.min_clearance == 1e-4
    p.write_text(yaml.safe_dump(_doc()) + "initial: [0, 0, 0, 0, 0, 0]\n")
    with pytest.raises(ProblemFileError, match=r"p\.yaml: invalid YAML: line \d+, column 1: duplicate key "
                                               r"'initial' \(first at line \d+\)"):
        load_problem(p)


def test_null_takes_the_default(tmp_path):
    doc = _doc()
    doc["planner"] = None
    doc["optimization"] = {"shortcut_iterations": None}
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(doc))
    spec = load_problem(p)
    assert spec.planner.options.time_limit == 10.0 and spec.optimization.shortcut_iterations == 50


def _all_problem_files() -> list[Path]:
    return [*bundled_examples().values(), *sorted(DATA.rglob("*.yaml"))]


@pytest.mark.parametrize("path", _all_problem_files(), ids=lambda p: p.name)
def test_json_schema_accepts_every_problem_file(path):
    validator = jsonschema.Draft202012Validator(problem_json_schema())
    doc = load_yaml(path.read_text(), path, ProblemFileError)
    assert [e.message for e in validator.iter_errors(doc)] == []


def test_json_schema_refuses_a_misspelt_key():
    jsonschema.Draft202012Validator.check_schema(problem_json_schema())
    validator = jsonschema.Draft202012Validator(problem_json_schema())
    doc = _doc("grasp-ball")
    doc["planer"] = doc.pop("planner")
    doc["graph"]["states"][0]["waypont"] = True
    found = list(validator.iter_errors(doc))
    messages = [e.message for e in found] + [c.message for e in found for c in e.context]
    assert "Additional properties are not allowed ('planer' was unexpected)" in messages
    assert "Additional properties are not allowed ('waypont' was unexpected)" in messages


def test_shipped_schema_is_the_generated_one(capsys):
    assert main(["schema"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == problem_json_schema() == json.loads(SHIPPED_SCHEMA.read_text())


@pytest.mark.parametrize("path", _all_problem_files(), ids=lambda p: p.name)
def test_every_problem_file_round_trips(tmp_path, path):
    spec = load_problem(path)
    dump_problem(spec, tmp_path / path.name)
    again = load_problem(tmp_path / path.name)
    fields = ("name", "initial", "goals", "bounds", "weights", "planner", "validation", "optimization",
              "solver", "constraints", "path_constraints", "graph", "factory", "project_initial",
              "project_goals", "goal_state")
    for f in fields:
        assert getattr(again, f) == getattr(spec, f), f
    assert [m.name for m in again.models] == [m.name for m in spec.models]


def test_section_tables_agree_with_the_library():
    from foliation.manipulation.graph import PROJECTORS
    from foliation.model.composite import MODEL_KINDS, ROOT_JOINTS, ModelSpec
    from foliation.optimization.solution import OptimizationOptions
    from foliation.planners.problem import ALL_PLANNERS
    from foliation.planners.result import CLOCKS, PlannerOptions
    from foliation.solver.newton import LineSearch, SolverOptions
    from foliation.validation.settings import VALIDATION_METHODS, ValidationSettings

    assert sections.PLANNER_NAMES == ALL_PLANNERS
    assert tuple(PROJECTORS) == sections.PROJECTOR_NAMES
    assert sections.ROOT_JOINT_NAMES == ROOT_JOINTS and sections.MODEL_KIND_NAMES == MODEL_KINDS
    assert tuple(x.value for x in LineSearch) == sections.LINE_SEARCH_NAMES
    assert CLOCKS == ("cpu", "wall") and VALIDATION_METHODS == ("certified", "discretized")
    from foliation.cli.solve import MIN_VALIDATION_STEP  # the CLI does not import pydantic at start

    assert sections.MIN_VALIDATION_STEP == MIN_VALIDATION_STEP
    # the defaults the schema shows are the library's
    for section, obj in ((sections.PlannerSection(), PlannerOptions()),
                         (sections.ValidationSection(), ValidationSettings()),
                         (sections.OptimizationSection(), OptimizationOptions()),
                         (sections.SolverSection(), SolverOptions())):
        for key in type(section).model_fields:
            if hasattr(obj, key):
                value = getattr(obj, key)
                assert getattr(section, key) == (value.value if isinstance(value, LineSearch) else value), key
    assert tuple(sections.ModelSection(name="m", urdf="u").placement) == ModelSpec("m", "u").placement


def test_a_document_built_in_python_names_no_file():
    with pytest.raises(ProblemFileError) as e:
        parse_problem({"schema": 1, "models": [{"name": "a/b", "urdf": "x"}], "initial": [], "goals": [[]]})
    assert e.value.file is None and e.value.key_path == ("models", 0, "name")
    assert str(e.value) == "models[0].name: expected a name without '/', got 'a/b'"


def test_json_schema_is_strict_json_and_reads_null_as_the_loader_does():
    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    json.loads(SHIPPED_SCHEMA.read_text(), parse_constant=refuse)  # no Infinity, no NaN
    validator = jsonschema.Draft202012Validator(problem_json_schema())
    doc = _doc()
    doc["planner"] = None                       # `planner:` left empty: the defaults
    doc["validation"] = {"min_clearance": None}
    assert [e.message for e in validator.iter_errors(doc)] == []
    doc["initial"] = None                       # a required key has no default
    assert [e.message for e in validator.iter_errors(doc)] != []


def _sections(cls):
    for sub in cls.__subclasses__():
        yield sub
        yield from _sections(sub)


def test_field_descriptions_are_the_attribute_docstrings_pydantic_reads():
    """Every section's field descriptions are the docstrings under the fields, exactly as
    pydantic's own ``use_attribute_docstrings`` extraction finds them."""
    import importlib

    for module in ("campaign.spec", "optimization.trajectory", "problems.pathfile_schema"):
        importlib.import_module(f"foliation.{module}")  # every kind of section
    from foliation.inputs import Section, attribute_docstrings

    docs_extraction = pytest.importorskip("pydantic._internal._docs_extraction")
    sections = list(_sections(Section))
    assert len(sections) > 30
    described = 0
    for cls in sections:
        expected = docs_extraction.extract_docstrings_from_cls(cls, use_inspect=True)
        assert attribute_docstrings(cls) == expected, cls
        own = cls.__annotations__
        for name, info in cls.model_fields.items():
            if name in own and name in expected:
                assert info.description == expected[name], (cls, name)
                described += 1
    assert described > 100
