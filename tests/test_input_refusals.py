"""Hostile problem, path and trajectory files: each a clean refusal naming the file and
the key path, exit code 2 from the command line, never a traceback."""

from __future__ import annotations

import copy
import json
import math

import pytest
import yaml

from foliation.cli.main import main
from foliation.errors import PathFileError, ProblemFileError
from foliation.fileio import MAX_DEPTH, MAX_INT_DIGITS, load_yaml
from foliation.problems import bundled_examples, load_problem, read_path_file


def _doc(name: str) -> dict:
    path = bundled_examples()[name]
    doc = load_yaml(path.read_text(), path, ProblemFileError)
    for m in doc["models"]:
        if "://" not in m["urdf"]:
            m["urdf"] = str(path.parent / m["urdf"])
    return doc


def _set(doc: dict, key_path: tuple, value) -> None:
    node = doc
    for k in key_path[:-1]:
        node = node[k] if not isinstance(node, dict) or k in node else node.setdefault(k, {})
    node[key_path[-1]] = value


# (problem, key path to change, value, key path of the error, message fragment)
PROBLEM_CASES = [
    ("ur5-obstacles", ("solver",), {"line_search": "nope"}, ("solver", "line_search"),
     "expected one of constant, increasing, armijo, got 'nope'"),
    ("grasp-ball", ("constraints", "grasp", "target"), {"x": 1}, ("constraints", "grasp", "target"),
     "expected a list, got a mapping {'x'}"),
    ("grasp-ball", ("constraints", "grasp", "target"), [0, [0.1], 0, 0, 0, 0, 1],
     ("constraints", "grasp", "target", 1), "expected a number, got [0.1]"),
    ("grasp-ball", ("graph", "states", 0, "constraints"), [["grasp"]],
     ("graph", "states", 0, "constraints", 0), "expected a string, got ['grasp']"),
    ("ur5-obstacles", ("planner", "name"), ["birrt"], ("planner", "name"), "expected one of"),
    ("grasp-ball", ("graph", "projector", "step"), [0.1], ("graph", "projector", "step"),
     "expected a number, got [0.1]"),
    ("grasp-ball", ("graph", "projector", "step"), -0.1, ("graph", "projector", "step"),
     "expected a number > 0, got -0.1"),
    ("grasp-ball", ("graph", "transitions", 0, "weight"), [1], ("graph", "transitions", 0, "weight"),
     "expected a number, got [1]"),
    ("grasp-ball", ("constraints", "placement", "rhs"), [0, [1], 0], ("constraints", "placement", "rhs", 1),
     "expected a number, got [1]"),
    ("grasp-ball", ("graph", "membership_tolerance"), [1], ("graph", "membership_tolerance"),
     "expected a number, got [1]"),
    ("ur5-obstacles", ("constraints",), {"l": {"type": "locked_joint", "joint": "ur5/elbow_joint",
                                                "value": ["x", "y"]}},
     ("constraints", "l", "value", 0), "expected a number, got 'x'"),
    ("grasp-ball", ("graph", "states"), True, ("graph", "states"), "expected a list, got true"),
    ("ur5-obstacles", ("schema",), True, ("schema",), "expected an integer, got true"),
    ("ur5-obstacles", ("schema",), 1.0, ("schema",), "expected an integer, got 1.0"),
    ("ur5-obstacles", ("name",), 5, ("name",), "expected a string, got 5"),
    ("ur5-obstacles", ("name",), ["a"], ("name",), "expected a string, got ['a']"),
    ("ur5-obstacles", ("models", 0, "name"), b"ur5", ("models", 0, "name"), "expected a string, got a bytes"),
    ("grasp-ball", ("constraints", "grasp", "target"), [0, 0.137, math.nan, 0.5, 0.5, -0.5, 0.5],
     ("constraints", "grasp", "target", 2), "expected a finite number, got .nan"),
    ("grasp-ball", ("constraints", "placement", "constant_rhs"), "false",
     ("constraints", "placement", "constant_rhs"), "expected true or false, got 'false'"),
    ("ur5-obstacles", ("validation", "min_clearance"), math.inf, ("validation", "min_clearance"),
     "expected a finite number, got .inf"),
    ("ur5-obstacles", ("validation",), {"method": "discretized", "step": math.inf}, ("validation", "step"),
     "expected a finite number, got .inf"),
    ("grasp-ball", ("graph", "transitions"), [], ("graph", "transitions"), "expected a non-empty list"),
    ("ur5-obstacles", ("validation",), {"method": "discretized", "step": 1e-9}, ("validation", "step"),
     "expected a number >= 0.0001, got 1e-09"),
    ("ur5-obstacles", ("goals",), [[1.57, -1.57, -1.8, 0, 0.8, 0]] * 1001, ("goals",),
     "expected at most 1000 items, got 1001"),
]


@pytest.mark.parametrize("name, key, value, where, message", PROBLEM_CASES,
                         ids=[f"{c[0]}:{'.'.join(map(str, c[1]))}={str(c[2])[:20]}" for c in PROBLEM_CASES])
def test_problem_file_refusals(tmp_path, capsys, name, key, value, where, message):
    doc = _doc(name)
    _set(doc, key, copy.deepcopy(value))
    p = tmp_path / "p.yaml"
    p.write_text(yaml.dump(doc, Dumper=yaml.Dumper) if isinstance(value, bytes) else yaml.safe_dump(doc))
    with pytest.raises(ProblemFileError) as e:
        load_problem(p).build()
    found = [(x.key_path, x.message) for x in e.value.errors]
    assert any(k == where and message in m for k, m in found), found
    assert all(x.file == str(p.resolve()) for x in e.value.errors)
    assert main(["solve", str(p), "-q", "--time-limit", "1"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and f"{p.resolve()}: {'.'.join(str(k) for k in where[:1])}" in err


@pytest.mark.parametrize("text, message", [
    ("schema: 1\nschema: 1\n", r"line 2, column 1: duplicate key 'schema' \(first at line 1\)"),
    ("schema: 1\ninitial: [" + "1" * 400 + "]\n",
     rf"line 2, column 11: an integer of 400 digits \(at most {MAX_INT_DIGITS}\)"),
    ("a: " + "[" * 5000 + "]" * 5000 + "\n", f"nested deeper than {MAX_DEPTH} levels"),
    ("a: " + "[" * 40 + "]" * 40 + "\n", f"nested deeper than {MAX_DEPTH} levels"),
    ("a: !!python/object:os.system ls\n", "could not determine a constructor"),
])
def test_yaml_refusals(tmp_path, text, message):
    p = tmp_path / "p.yaml"
    p.write_text(text)
    with pytest.raises(ProblemFileError, match=rf"p\.yaml: invalid YAML: .*{message}"):
        load_problem(p)


def test_yaml_1_2_numbers_are_numbers(tmp_path):
    doc = _doc("ur5-obstacles")
    text = yaml.safe_dump(doc) + "validation: {method: certified, min_clearance: 1e-4}\n"
    text = text.replace("validation:\n  method: certified\n", "", 1)
    p = tmp_path / "p.yaml"
    p.write_text(text.replace("time_limit: 30", "time_limit: 1e308"))
    spec = load_problem(p)
    assert spec.validation.min_clearance == 1e-4 and spec.planner.options.time_limit == 1e308


@pytest.fixture(scope="module")
def path_doc(solved_file) -> dict:
    return json.loads(solved_file("grasp-ball", 1).read_text())


PATH_CASES = [
    (("layout",), ["a", "b"], ("layout", 0), "expected a mapping with keys among name, type"),
    (("waypoints",), None, ("waypoints",), "expected a list, got null"),
    (("waypoints",), 5, ("waypoints",), "expected a list, got 5"),
    (("segments",), None, ("segments",), "expected a list, got null"),
    (("segments", 0), 5, ("segments", 0), "expected a mapping with keys among t0, t1"),
    (("solved",), "no", ("solved",), "expected true or false, got 'no'"),
    (("samples", "t", 3), None, ("samples", "t", 3), "expected a number, got null"),
    (("samples", "q", 2, 1), None, ("samples", "q", 2, 1), "expected a number, got null"),
    (("samples", "step"), None, ("samples", "step"), "a solved path's samples need their step"),
    (("segments", 1, "t0"), None, ("segments", 1, "t0"), "expected a number, got null"),
    (("segments", 0, "waypoints"), [0.0, 471.9], ("segments", 0, "waypoints", 0),
     "expected an integer, got 0.0"),
    (("schema",), 2, ("schema",), "unsupported path file schema 2"),
]


@pytest.mark.parametrize("key, value, where, message", PATH_CASES,
                         ids=[f"{'.'.join(map(str, c[0]))}={c[1]!s:.12}" for c in PATH_CASES])
def test_path_file_refusals(tmp_path, capsys, path_doc, key, value, where, message):
    doc = copy.deepcopy(path_doc)
    _set(doc, key, value)
    p = tmp_path / "path.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(PathFileError) as e:
        read_path_file(p)
    found = [(x.key_path, x.message) for x in e.value.errors]
    assert any(k == where and message in m for k, m in found), found
    assert main(["check", "grasp-ball", str(p)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and str(p) in err


@pytest.mark.parametrize("content, message", [
    ("[" * 100000 + "]" * 100000, f"nested deeper than {MAX_DEPTH} levels"),
    ('{"schema": ' + "1" * 5000 + "}", f"an integer of 5000 digits \\(at most {MAX_INT_DIGITS}\\)"),
    ('{"schema": 1, "schema": 1}', "duplicate key 'schema'"),
    (b"\xff\xfe\x00garbage", "not a text path file"),
])
def test_path_file_text_refusals(tmp_path, content, message):
    p = tmp_path / "path.json"
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content)
    with pytest.raises(PathFileError, match=rf"path\.json: .*{message}"):
        read_path_file(p)


def test_trajectory_file_refusals(tmp_path):
    from foliation.optimization.trajectory import read_trajectory

    p = tmp_path / "t.json"
    p.write_text(json.dumps({"schema": 1, "format": "foliation-trajectory", "layout": [], "segments": [],
                             "t": [0, math.nan], "s": [0, 1], "q": [[], []], "v": [[], [1]], "a": "x"}))
    with pytest.raises(PathFileError) as e:
        read_trajectory(p)
    found = {(x.key_path, x.message) for x in e.value.errors}
    assert (("t", 1), "expected a finite number, got .nan") in found
    assert (("a",), "expected a list, got 'x'") in found
    c = tmp_path / "t.csv"
    c.write_text("t,q:j,v:j,a:j\n0,0,0,0\n0.1,nan,0,0\n")
    with pytest.raises(PathFileError, match=r"t\.csv: row 3, column 'q:j': non-finite number"):
        read_trajectory(c)
    c.write_text("t,q:j,v:j,a:j\n0.1,0,0,0\n0,0,0,0\n")
    with pytest.raises(PathFileError, match=r"t\.csv: row 3: times decrease"):
        read_trajectory(c)


def test_every_error_line_names_the_file(tmp_path, capsys):
    doc = _doc("ur5-obstacles")
    doc["planner"] = {"name": "birt", "time_limit": "5"}
    doc["initial"] = [0, "x", 0, 0, 0, 0]
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(doc))
    assert main(["solve", str(p), "-q"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3
    assert all(str(p.resolve()) in line for line in lines)


