"""Configurations to draw: tile positions and the bonds between tiles.

A picture needs the positions of the tiles and which neighbours are bonded;
both come from the simulator (:mod:`tiltcore.sim`), so nothing in the
package knows the rules. Kept apart from the colours and from the drawing
so the raster, SVG and animation code ask one place for them.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..model import Instance
from ..sim import Frame, Simulator

# -- bonds ---------------------------------------------------------------------------------


def bond_flags(instance: Instance, xy: Sequence[tuple[int, int]], polyominoes: Sequence[Sequence[int]]) -> tuple[np.ndarray, np.ndarray]:
    """Which tiles are bonded to their east and to their south neighbour.

    Two adjacent tiles of one polyomino whose facing glues stick are bonded
    (bonds never break, and positions alone decide them).

    Returns
    -------
    east, south : ndarray of bool, shape (n,)
    """
    n = len(xy)
    east = np.zeros(n, dtype=bool)
    south = np.zeros(n, dtype=bool)
    if n < 2:
        return east, south
    group = np.full(n, -1, dtype=np.int64)
    for g, members in enumerate(polyominoes):
        if len(members) > 1:
            group[list(members)] = g
    if (group < 0).all():
        return east, south
    at = {tuple(c): i for i, c in enumerate(xy)}
    rules, tiles = instance.glue_rules, instance.tiles
    for i, (x, y) in enumerate(xy):
        if group[i] < 0:
            continue
        for out, (dx, dy), edge, facing in ((east, (1, 0), 1, 3), (south, (0, 1), 2, 0)):
            j = at.get((x + dx, y + dy))
            if j is not None and group[j] == group[i] and rules.sticks(tiles[i].glues[edge], tiles[j].glues[facing]):
                out[i] = True
    return east, south


# -- configurations ----------------------------------------------------------------------------


def _positions(instance: Instance, xy: Sequence[Sequence[int]] | None) -> Instance:
    if xy is None:
        return instance
    return instance.with_positions([tuple(int(v) for v in c) for c in xy])


def configuration(instance: Instance, xy: Sequence[Sequence[int]] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, Frame]:
    """Positions, bonds and the frame of one configuration (the instance's own if ``xy`` is None)."""
    sim = Simulator(_positions(instance, xy))
    f = sim.frame(True)
    east, south = bond_flags(instance, f.xy, f.polyominoes)
    return np.array(f.xy, dtype=np.int64).reshape(-1, 2), east, south, f
