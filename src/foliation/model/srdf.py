"""Reading the parts of SRDF files that concern collision checking.

Only ``<disable_collisions link1=... link2=.../>`` is read here; link names are those of
the URDF, without the model prefix, which the caller adds.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from foliation.errors import ModelError

__all__ = ["read_disabled_collisions", "parse_srdf"]


def parse_srdf(path: Path) -> ET.Element:
    """Parse an SRDF file, raising :class:`ModelError` with the file name on bad XML."""
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ModelError(f"{path}: not a valid SRDF (XML) file: {exc}") from None
    except OSError as exc:
        raise ModelError(f"{path}: cannot read SRDF file: {exc}") from None


def read_disabled_collisions(path: Path) -> list[tuple[str, str]]:
    """Return the link pairs of the ``<disable_collisions>`` elements of an SRDF file."""
    root = parse_srdf(path)
    pairs = []
    for el in root.iter("disable_collisions"):
        a, b = el.get("link1"), el.get("link2")
        if not a or not b:
            raise ModelError(f"{path}: <disable_collisions> needs attributes link1 and link2")
        pairs.append((a, b))
    return pairs
