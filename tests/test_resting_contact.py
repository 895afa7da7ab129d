"""Resting contact: objects rest CONTACT_GAP above their support polygon, so a polygon
drawn on the support's collision surface just works, and collision geometry rising above
the polygon by more than the gap is still a collision, named."""

from __future__ import annotations

from pathlib import Path

import yaml

from foliation.cli.main import main

DATA = Path(__file__).parent / "data"
TABLE = DATA / "resting" / "ball-on-table.yaml"


def _variant(tmp_path, edit=None, srdf_edit=None) -> str:
    d = yaml.safe_load(TABLE.read_text())
    for m in d["models"]:
        for key in ("urdf", "srdf"):
            if key in m and not m[key].startswith("package://"):
                m[key] = str(TABLE.parent / m[key])
    if srdf_edit is not None:
        srdf = tmp_path / "table.srdf"
        srdf.write_text(srdf_edit((TABLE.parent / "table.srdf").read_text()))
        d["models"][2]["srdf"] = str(srdf)
    if edit is not None:
        edit(d)
    p = tmp_path / "p.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return str(p)


def test_a_table_whose_polygon_lies_on_its_collision_box_is_solved_and_checked(tmp_path, capsys):
    out = tmp_path / "path.json"
    assert main(["solve", str(TABLE), "--seed", "7", "-o", str(out), "-q"]) == 0
    assert main(["check", str(TABLE), str(out)]) == 0
    assert "valid" in capsys.readouterr().out


def test_an_obstacle_box_top_is_a_support_too(tmp_path):
    p = DATA / "obstacles" / "ball-on-box.yaml"
    out = tmp_path / "path.json"
    assert main(["solve", str(p), "--seed", "1", "-o", str(out), "-q"]) == 0
    assert main(["check", str(p), str(out)]) == 0


def test_without_the_gap_the_resting_ball_touches_the_table(tmp_path, capsys):
    p = _variant(tmp_path, edit=lambda d: d["factory"].update(contact_gap=0.0))
    assert main(["solve", p, "-q"]) == 2
    err = capsys.readouterr().err
    assert "initial configuration is invalid: collision between pokeball/base_link_0 and table/top_0" in err


def test_collision_geometry_above_the_polygon_by_more_than_the_gap_collides(tmp_path, capsys):
    # the polygon 1 mm under the collision surface: the resting ball sinks 0.5 mm into the top
    p = _variant(tmp_path, srdf_edit=lambda s: s.replace(" 0.2\n", " 0.199\n"))
    assert main(["solve", p, "-q"]) == 2
    err = capsys.readouterr().err
    assert "collision between pokeball/base_link_0 and table/top_0" in err and "Traceback" not in err
