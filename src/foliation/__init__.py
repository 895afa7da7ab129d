"""foliation: manipulation planning on constraint graphs, with pinocchio and coal.

The package reads bottom to top like the lecture it implements: the composite robot
(:mod:`foliation.model`), its configuration space (:mod:`foliation.configuration`),
collision checking (:mod:`foliation.collision`), paths (:mod:`foliation.paths`) and their
validation (:mod:`foliation.validation`), motion planners (:mod:`foliation.planners`),
path optimization (:mod:`foliation.optimization`), and problem files
(:mod:`foliation.problems`).
"""

from foliation.errors import FoliationError

__version__ = "0.1.0"

__all__ = ["FoliationError", "__version__"]
