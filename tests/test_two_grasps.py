"""Two grippers holding one object: the factory makes the grasps of an object held twice
implicit (two explicit holds would set the same joint), so an in-air handover plans and
passes ``foliation check``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from foliation.cli.main import main
from foliation.constraints import ExplicitPose
from foliation.problems import load_problem

HANDOVER = Path(__file__).parent / "data" / "handover" / "handover.yaml"
BOTH = "a/gripper grasps bar/left : b/gripper grasps bar/right"


def test_an_object_held_twice_has_implicit_grasps_only():
    pb = load_problem(HANDOVER).build()
    both = pb.graph.state(BOTH)
    assert not any(isinstance(c, ExplicitPose) for c in both.constraints)
    one = pb.graph.state("a/gripper grasps bar/left")
    assert any(isinstance(c, ExplicitPose) for c in one.constraints)  # held once: explicit hold


def test_in_air_handover_solved_and_checked(tmp_path, capsys):
    out = tmp_path / "path.json"
    assert main(["solve", str(HANDOVER), "--seed", "7", "-o", str(out), "-q"]) == 0
    assert main(["check", str(HANDOVER), str(out)]) == 0
    assert "valid" in capsys.readouterr().out
    pb = load_problem(HANDOVER).build()
    doc = json.loads(out.read_text())
    states = []
    for q in doc["waypoints"]:
        name = pb.graph.state_of(np.array(q)).name
        if not states or states[-1] != name:
            states.append(name)
    # the bar changes hands in the air: both grippers hold it in between
    assert states[0] == "a/gripper grasps bar/left" and states[-1] == "b/gripper grasps bar/right"
    assert BOTH in states
