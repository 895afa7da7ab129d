"""Resolution of model file locations.

Model files are named by plain paths (relative to a base folder, usually the folder of
the problem file) or by ``package://NAME/...`` URIs. A package URI is looked up in the
package folders given by the caller, then in the data of the ``example-robot-data``
distribution (``package://example-robot-data/robots/ur_description/...``), then in the
scenes bundled with foliation (``package://foliation/scenes/...``).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from importlib import metadata, resources
from pathlib import Path

from foliation.errors import ModelError

__all__ = ["package_dirs", "resolve", "bundled_scenes_dir"]


def bundled_scenes_dir() -> Path:
    """Folder of the scene files shipped with foliation."""
    return Path(str(resources.files("foliation.problems") / "data" / "scenes"))


@functools.lru_cache(maxsize=1)
def _example_robot_data_share() -> Path | None:
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        return None
    share = Path(str(dist.locate_file("cmeel.prefix/share")))
    return share if (share / "example-robot-data").is_dir() else None


def package_dirs(extra: Sequence[str | Path] = ()) -> list[Path]:
    """Folders in which ``package://NAME`` is looked up as ``FOLDER/NAME``, in order."""
    dirs = [Path(d) for d in extra]
    share = _example_robot_data_share()
    if share is not None:
        dirs.append(share)
    return dirs


def resolve(location: str | Path, base: str | Path | None = None,
            extra_package_dirs: Sequence[str | Path] = (), what: str = "model file") -> Path:
    """Return the absolute path of a model file.

    Args:
        location: a path (absolute, or relative to ``base``) or a ``package://`` URI.
        base: folder against which relative paths are resolved (default: current folder).
        extra_package_dirs: folders searched first for ``package://`` URIs.
        what: what the file is, for the error message.

    Raises:
        ModelError: the file does not exist; the message says where it was looked for.
    """
    loc = str(location)
    if loc.startswith("package://"):
        rest = loc[len("package://"):]
        pkg, _, sub = rest.partition("/")
        if pkg == "foliation":
            candidates = [bundled_scenes_dir().parent / sub]
        else:
            candidates = [d / pkg / sub for d in package_dirs(extra_package_dirs)]
        for c in candidates:
            if _is_file(c):
                return c.resolve()
        where = ", ".join(str(c) for c in candidates) or "no package folder"
        hint = ""
        if pkg == "example-robot-data" and _example_robot_data_share() is None:
            hint = " (the example-robot-data package is not installed)"
        raise ModelError(f"{what} {loc!r} not found{hint}; looked in: {where}"
                         f"{_close_files(candidates)}")
    if loc.startswith("file://"):
        loc = loc[len("file://"):]
    p = Path(loc).expanduser()
    if not p.is_absolute():
        p = Path(base if base is not None else Path.cwd()) / p
    if not _is_file(p):
        raise ModelError(f"{what} {str(location)!r} not found (looked for {p}){_close_files([p])}")
    return p.resolve()


def _close_files(candidates) -> str:
    """``"; close matches: a.urdf, b.urdf"`` from the folders of the candidate paths."""
    import difflib

    names: dict[str, None] = {}
    for c in candidates:
        folder = Path(c).parent
        try:
            pool = [f.name for f in folder.iterdir() if _is_file(f)] if folder.is_dir() else []
        except (OSError, ValueError):  # unreadable, or a name the system cannot look up
            continue
        if pool:
            for m in difflib.get_close_matches(Path(c).name, pool, n=3, cutoff=0.6):
                names[m] = None
    return f"; close matches: {', '.join(names)}" if names else ""


def _is_file(p: Path) -> bool:
    """Whether ``p`` is a file; ``False`` for a name the system cannot even look up (too
    long, a NUL byte)."""
    try:
        return p.is_file()
    except (OSError, ValueError):
        return False
