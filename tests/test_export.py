"""Constraint graph pictures: DOT, SVG (Graphviz or pure Python) and HTML."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET

import pytest

from foliation.cli.main import main
from foliation.manipulation.export import to_dot, to_html, to_svg
from foliation.problems import load_problem, resolve_problem


@pytest.fixture(scope="module")
def graph():
    return load_problem(resolve_problem("grasp-ball-in-box")).build().graph


def test_dot_lists_states_transitions_and_constraints(graph):
    dot = to_dot(graph, highlight="placement")
    for s in graph.states:
        assert f'"{s.name}"' in dot
    for t in graph.transitions:
        assert f'"{t.source.name}" -> "{t.target.name}"' in dot and t.name in dot
    assert "gripperAboveBall" in dot and "placement/complement" in dot
    assert dot.count("->") == len(graph.transitions)
    assert 'fillcolor="#ffd54f"' in dot


def test_a_state_named_like_its_constraint_reads_once(graph):
    # grasp-ball-in-box's state `grasp` is made of the constraint `grasp`
    dot = to_dot(graph)
    assert '"grasp" [label="grasp' in dot and "grasp\\ngrasp" not in dot
    assert "placement\\nplacement\\n" not in dot and "placement\\nplacement\"" not in dot


@pytest.mark.parametrize("use_dot", [False, pytest.param(True, marks=pytest.mark.skipif(
    shutil.which("dot") is None, reason="Graphviz's dot is not installed (Debian package graphviz)"))])
def test_svg_is_valid_and_shows_statistics(graph, use_dot):
    stats = {"grasp-ball": {"chosen": 12, "success": 3,
                            "failures": {"target_projection": 7, "path_projection": 0, "collision": 2}}}
    svg = to_svg(graph, stats, use_dot=use_dot)
    root = ET.fromstring(svg[svg.index("<svg"):])
    text = " ".join(t.text or "" for t in root.iter() if t.tag.endswith("text"))
    for s in graph.states:
        assert s.name in text
    assert "chosen 12, ok 3" in text


def test_html_page_has_table(graph):
    page = to_html(graph, title="box")
    assert page.startswith("<!DOCTYPE html>") and page.count("<tr>") == len(graph.transitions) + 1


def test_cli_graph(tmp_path, capsys):
    out = tmp_path / "g.html"
    assert main(["graph", "grasp-ball", "-o", str(out), "--no-dot"]) == 0
    assert "transit" in out.read_text()
    assert main(["graph", "grasp-ball", "-o", str(tmp_path / "g.png")]) == 2
    assert main(["graph", "ur5-obstacles", "-o", str(tmp_path / "g.svg")]) == 2
    assert main(["graph", "grasp-ball", "-o", str(tmp_path / "g.svg"), "--highlight", "placment"]) == 2
    assert "placement" in capsys.readouterr().err
