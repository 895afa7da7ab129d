"""Web viewer (optional extra ``viewer``): robots, configurations, paths, roadmaps.

``from foliation.viewer import Viewer; v = Viewer(robot); v.show(q); v.play(path)``.
Nothing in the library imports this package (only the CLI does); viser is imported when a
:class:`Viewer` is made, with an error naming the extra when it is missing.
"""

from foliation.viewer.geometry import DisplayMesh, display_meshes
from foliation.viewer.timeline import SegmentLabel, Timeline
from foliation.viewer.viewer import Viewer, default_frame

__all__ = ["DisplayMesh", "SegmentLabel", "Timeline", "Viewer", "default_frame", "display_meshes"]
