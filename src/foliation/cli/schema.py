"""``foliation schema``: print the JSON Schema of problem files.

Editors complete and check problem files with it: with the YAML language server (VS Code's
YAML extension, Neovim, Helix...), put ``# yaml-language-server: $schema=<path to the
schema>`` on the first line of a problem file, or map a glob to it in the editor's
settings (``yaml.schemas``).
"""

from __future__ import annotations

import argparse
import json

from foliation.cli.common import EXIT_OK

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    return sub.add_parser("schema", help="print the JSON Schema of problem files",
                          description="Print the JSON Schema (draft 2020-12) of problem files, "
                          "for editors and other validators.")


def run(args) -> int:
    from foliation.problems.sections import problem_json_schema

    print(json.dumps(problem_json_schema(), indent=2, allow_nan=False))
    return EXIT_OK
