"""Problem files: strict parsing, errors naming key and file, round trip."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from foliation.errors import FoliationError, ProblemFileError
from foliation.problems import bundled_examples, dump_problem, load_problem, resolve_problem


def write(tmp_path, doc, name="p.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc))
    return p


@pytest.fixture
def doc():
    src = resolve_problem("ur5-obstacles")
    d = yaml.safe_load(src.read_text())
    for m in d["models"]:
        if not m["urdf"].startswith("package://"):
            m["urdf"] = str(src.parent / m["urdf"])
    return d


def test_bundled_examples_listed():
    assert "ur5-obstacles" in bundled_examples()


def test_unknown_key_names_key_and_file(tmp_path, doc):
    doc["plannr"] = {"name": "birrt"}
    p = write(tmp_path, doc)
    with pytest.raises(ProblemFileError) as e:
        load_problem(p)
    assert "plannr" in str(e.value) and str(p) in str(e.value) and "planner" in str(e.value)


def test_unknown_nested_key(tmp_path, doc):
    doc["models"][0]["rootjoint"] = "anchor"
    with pytest.raises(ProblemFileError, match=r"models\[0\].*rootjoint.*root_joint"):
        load_problem(write(tmp_path, doc))


def test_wrong_schema(tmp_path, doc):
    doc["schema"] = 99
    with pytest.raises(ProblemFileError, match="schema"):
        load_problem(write(tmp_path, doc))


def test_wrong_configuration_size(tmp_path, doc):
    doc["initial"] = [0.2, -1.57, -1.8]
    spec = load_problem(write(tmp_path, doc))
    with pytest.raises(FoliationError, match=r"initial.*6 coordinates"):
        spec.build()


def test_configuration_by_joint_name(tmp_path, doc):
    doc["initial"] = {"ur5/shoulder_pan_joint": 0.2, "ur5/shoulder_lift_joint": -1.57,
                      "ur5/elbow_joint": -1.8, "ur5/wrist_2_joint": 0.8}
    pb = load_problem(write(tmp_path, doc)).build()
    np.testing.assert_allclose(pb.q_init, [0.2, -1.57, -1.8, 0, 0.8, 0])


def test_unknown_joint_name_suggests(tmp_path, doc):
    doc["initial"] = {"ur5/shoulder_pan": 0.2}
    with pytest.raises(FoliationError, match="shoulder_pan_joint"):
        load_problem(write(tmp_path, doc)).build()


def test_missing_urdf(tmp_path, doc):
    doc["models"][1]["urdf"] = "nowhere/obstacles.urdf"
    with pytest.raises(FoliationError, match="nowhere/obstacles.urdf"):
        load_problem(write(tmp_path, doc)).build()


def test_relative_paths_are_relative_to_file(tmp_path):
    import os
    import shutil

    from foliation.model.resources import bundled_scenes_dir

    scenes = tmp_path / "scenes"
    shutil.copytree(bundled_scenes_dir(), scenes)
    src = resolve_problem("ur5-obstacles")
    d = yaml.safe_load(src.read_text())
    for m in d["models"]:
        m["urdf"] = m["urdf"].replace("package://foliation/", "")   # scenes/... relative
    p = write(tmp_path, d)
    spec = load_problem(p)
    sub = tmp_path / "a" / "b"
    dump_problem(spec, sub / "copy.yaml")
    text = (sub / "copy.yaml").read_text()
    assert os.path.join("..", "..", "scenes", "wall.urdf") in text  # rewritten for the new folder
    again = load_problem(sub / "copy.yaml")
    assert again.build().robot.collision_model.ngeoms == spec.build().robot.collision_model.ngeoms


def test_bundled_problem_copied_elsewhere_still_loads(tmp_path):
    src = resolve_problem("grasp-ball")
    (tmp_path / "copy.yaml").write_text(src.read_text())
    pb = load_problem(tmp_path / "copy.yaml").build()
    assert pb.graph.state_of(pb.q_init).name == "placement"


def test_round_trip(tmp_path):
    spec = load_problem(resolve_problem("ur5-obstacles"))
    dump_problem(spec, tmp_path / "one.yaml")
    one = load_problem(tmp_path / "one.yaml")
    dump_problem(one, tmp_path / "two.yaml")
    assert (tmp_path / "one.yaml").read_text() == (tmp_path / "two.yaml").read_text()
    assert one.planner == spec.planner and one.validation == spec.validation
    assert list(one.initial) == list(spec.initial) and one.goals == spec.goals


def test_missing_file():
    with pytest.raises(ProblemFileError, match="no such problem file"):
        resolve_problem("/no/such/problem.yaml")


def test_optimization_iterations_are_checked(tmp_path, doc):
    doc["optimization"] = {"shortcut_iterations": 10, "partial_shortcut_iterations": 5}
    spec = load_problem(write(tmp_path, doc))
    assert (spec.optimization.shortcut_iterations, spec.optimization.partial_shortcut_iterations) == (10, 5)
    doc["optimization"] = {"partial_shortcut_iterations": -1}
    with pytest.raises(ProblemFileError, match="partial_shortcut_iterations.*>= 0"):
        load_problem(write(tmp_path, doc, "neg.yaml"))
    doc["optimization"] = {"partial_shortcut": 3}
    with pytest.raises(ProblemFileError, match="partial_shortcut_iterations"):
        load_problem(write(tmp_path, doc, "typo.yaml"))


def test_model_and_query_errors_name_the_file_and_the_key(tmp_path, doc, capsys):
    from foliation.cli.main import main

    bad = dict(doc, models=[dict(m) for m in doc["models"]])
    bad["models"][0]["urdf"] = "package://example-robot-data/robots/ur_description/urdf/ur5_robt.urdf"
    p = write(tmp_path, bad, "urdf.yaml")
    with pytest.raises(ProblemFileError) as e:
        load_problem(p).build()
    msg = str(e.value)
    assert str(p) in msg and "models[0]" in msg and "close matches: ur5_robot.urdf" in msg
    oob = dict(doc, initial=[9.0, -1.57, -1.8, 0, 0.8, 0])
    p = write(tmp_path, oob, "oob.yaml")
    assert main(["solve", str(p), "-q", "-o", str(tmp_path / "out.json")]) == 2
    err = capsys.readouterr().err
    assert f"{p}: initial:" in err and "shoulder_pan_joint" in err and "outside bounds" in err
    assert not (tmp_path / "out.json").exists()
