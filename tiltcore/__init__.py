"""tilt: motion plans for assembling polyominoes in the tilt model.

The engine: the model (:mod:`tiltcore.model`), the one implementation of its
rules (:mod:`tiltcore.sim` over :mod:`tiltcore.engine`), file formats,
instance generation, geometry and the planners. Importing it also lets a
notebook show an :class:`Instance` as its board (:mod:`tiltcore.render.notebook`).
"""

from .formats import FormatError, load, loads, save
from .model import Board, GlueRules, Instance, InstanceError, Tile
from .sim import Simulator, replay, verify
from .render.notebook import show_in_notebooks

show_in_notebooks()  # a notebook shows an Instance as its board; see tiltcore.render.notebook

__all__ = [
    "Board", "GlueRules", "Instance", "InstanceError", "Tile", "FormatError",
    "Simulator", "load", "loads", "save", "replay", "verify",
]
__version__ = "0.1.0"
