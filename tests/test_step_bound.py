"""The row-free bound of the step heuristics never exceeds the heuristic itself."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tiltcore.engine import goals as Gl
from tiltcore.engine.grid import bfs_distance


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([Gl.MMP, Gl.MMPT, Gl.DFP]), st.integers(0, 6), st.integers(1, 60))
def test_tile_bound_is_at_most_tile_h(seed, hmode, thresh, weight) -> None:
    rng = np.random.default_rng(seed)
    w, h = 9, 8
    pw = w + 2
    blocked = np.ones(pw * (h + 2), np.uint8)
    for y in range(1, h + 1):
        for x in range(1, w + 1):
            blocked[y * pw + x] = rng.random() < 0.25
    offs = np.array([-pw, 1, pw, -1], np.int64)
    open_cells = np.nonzero(blocked == 0)[0]
    if len(open_cells) < 2:
        return
    area = rng.choice(open_cells, size=min(4, len(open_cells)), replace=False).astype(np.int64)
    d_area = Gl.distance_with_walls(bfs_distance(blocked, area, offs), blocked, offs)
    dfp = bfs_distance(blocked, area[:1], offs)
    dmaps = np.zeros((1, blocked.shape[0]), np.int16)
    queue = np.zeros(blocked.shape[0], np.int64)
    cells = np.arange(pw, blocked.shape[0] - pw)
    for _ in range(40):
        t = int(rng.choice(open_cells))
        x = int(rng.choice(cells))  # destinations may lie on walls
        Gl.fill_distances(dmaps[0], x, blocked, offs, queue)
        exact = Gl.tile_h(t, x, 0, hmode, dfp, d_area, thresh, weight, dmaps, pw)
        bound = Gl.tile_bound(t, x, hmode, dfp, d_area, thresh, weight, pw)
        assert bound <= exact, (t, x, hmode)
        if hmode == Gl.DFP:
            assert bound == exact
