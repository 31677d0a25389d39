"""The board editor's drawing: a draft as an image and meshes, and the cells under the pointer.

:class:`DraftScene` draws a :class:`~app.viewer.draft.BoardDraft` into one
client's scene afresh after each edit, problem cells marked; the two pointer
functions turn a click's ray or a shift-drag's screen rectangle into board
cells for the top-down camera the viewer uses.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import viser

from .draft import BoardDraft, Cell
from .scene import (_MARK_OFFSET, _MARK_SCALE, EDGE, EDGE_SIZE, FLOOR, GLUE_PALETTE, SEED, TARGET_FILL,
                    TARGET_LINE, TILE_PALETTE, TILE_SIZE, WALL, albedo, box_mesh, disk_mesh, palette_color,
                    remove_handles)

PROBLEM = (235, 60, 60)


def draft_image(draft: BoardDraft, bad: set[Cell], max_pixels: int = 2048) -> np.ndarray:
    """The draft's cells as an RGB image (row 0 north): walls, floor, target, problem cells."""
    w, h = draft.width, draft.height
    ppc = int(max(2, min(48, max_pixels // max(w, h))))
    cells = np.empty((h, w, 3), np.uint8)
    cells[:] = FLOOR
    for x, y in draft.target:
        if draft.inside(x, y):
            cells[y, x] = TARGET_FILL
    walls = np.array([[ch == "#" for ch in row] for row in draft.rows], dtype=bool)
    cells[walls] = WALL
    for x, y in bad:
        if draft.inside(x, y):
            cells[y, x] = PROBLEM
    img = np.repeat(np.repeat(cells, ppc, axis=0), ppc, axis=1)
    if ppc >= 8:  # a grid, so cells can be aimed at
        img[::ppc, :] = (img[::ppc, :] * 0.85).astype(np.uint8)
        img[:, ::ppc] = (img[:, ::ppc] * 0.85).astype(np.uint8)
    return img


class DraftScene:
    """Draws a draft into one client's scene (redrawn after each edit)."""

    def __init__(self, client: viser.ClientHandle, prefix: str = "/editor"):
        self.client = client
        self.prefix = prefix
        self.handles: list[Any] = []

    def draw(self, draft: BoardDraft, bad: set[Cell]) -> None:
        """Draw the draft afresh, the cells in ``bad`` marked as problems."""
        scene, p = self.client.scene, self.prefix
        w, h = draft.width, draft.height
        layer = max(0.03, 0.004 * max(w, h))
        self.clear()
        img = np.flipud(draft_image(draft, bad)).copy()
        self.handles.append(scene.add_image(f"{p}/floor", img, float(w), float(h), position=(w / 2, -h / 2, 0.0),
                                            format="png", cast_shadow=False, receive_shadow=False))
        target = {(int(c[0]), int(c[1])) for c in draft.target}
        segs = []
        for x, y in target:
            wx, wy = float(x), -float(y)
            for (nx, ny), seg in (((x, y - 1), [[wx, wy], [wx + 1, wy]]), ((x, y + 1), [[wx, wy - 1], [wx + 1, wy - 1]]),
                                  ((x - 1, y), [[wx, wy], [wx, wy - 1]]), ((x + 1, y), [[wx + 1, wy], [wx + 1, wy - 1]])):
                if (nx, ny) not in target:
                    segs.append([[*seg[0], layer], [*seg[1], layer]])
        if segs:
            self.handles.append(scene.add_line_segments(f"{p}/target", np.array(segs, np.float32), TARGET_LINE,
                                                        thickness=0.09))
        tiles = draft.tiles
        if not tiles:
            return
        n = len(tiles)
        kinds = draft.kinds()
        kind_colors = {k: palette_color(TILE_PALETTE, i) for i, k in enumerate(kinds)}
        labels = sorted({g for t in tiles for g in t["glues"] if g is not None})
        glue_colors = {g: palette_color(GLUE_PALETTE, i) for i, g in enumerate(labels)}
        world = np.array([[t["x"] + 0.5, -(t["y"] + 0.5), 0.0] for t in tiles], np.float32)
        ident = np.tile(np.array([1.0, 0.0, 0.0, 0.0], np.float32), (n, 1))
        v, f = box_mesh(TILE_SIZE, TILE_SIZE, 3 * layer)
        colors = albedo([kind_colors[tuple(t["glues"])] for t in tiles])
        self.handles.append(scene.add_batched_meshes_simple(f"{p}/tiles", v, f, ident, world, batched_colors=colors,
                                                            cast_shadow=False, receive_shadow=False, lod="off"))
        ev, ef = box_mesh(EDGE_SIZE, EDGE_SIZE, 2 * layer)
        self.handles.append(scene.add_batched_meshes_simple(f"{p}/tile_edges", ev, ef, ident, world,
                                                            batched_colors=albedo(EDGE)[0], cast_shadow=False,
                                                            receive_shadow=False, lod="off"))
        marks = [(i, e) for i, t in enumerate(tiles) for e in range(4) if t["glues"][e] is not None]
        if marks:
            ub, uf = box_mesh(1.0, 1.0, 1.0, -0.5)
            pos = np.array([[world[i, 0] + _MARK_OFFSET[e][0], world[i, 1] + _MARK_OFFSET[e][1], 4 * layer]
                            for i, e in marks], np.float32)
            self.handles.append(scene.add_batched_meshes_simple(
                f"{p}/glues", ub, uf, ident[:1].repeat(len(marks), 0), pos,
                batched_scales=np.array([_MARK_SCALE[e] for _, e in marks], np.float32),
                batched_colors=albedo([glue_colors[tiles[i]["glues"][e]] for i, e in marks]),
                cast_shadow=False, receive_shadow=False, lod="off"))
        seed = next((i for i, t in enumerate(tiles) if t.get("fixed")), None)
        if seed is not None:
            dv, df = disk_mesh(0.17, 6 * layer)
            self.handles.append(scene.add_mesh_simple(f"{p}/seed", dv, df, color=tuple(int(c) for c in albedo(SEED)[0]),
                                                      position=tuple(float(c) for c in world[seed]),
                                                      cast_shadow=False, receive_shadow=False))

    def clear(self) -> None:
        """Take the draft off the scene."""
        remove_handles(self.handles)


def cell_of_ray(origin: tuple, direction: tuple) -> Cell | None:
    """The board cell a pointer ray meets on the floor (z = 0), if it points down."""
    ox, oy, oz = (float(c) for c in origin)
    dx, dy, dz = (float(c) for c in direction)
    if dz >= 0:
        return None
    t = -oz / dz
    return int(math.floor(ox + t * dx)), int(math.floor(-(oy + t * dy)))


def cells_of_rect(camera: Any, lo: tuple, hi: tuple) -> list[Cell]:
    """The cells under a screen rectangle (corners 0..1) for the top-down camera the viewer uses."""
    px, py, pz = (float(c) for c in camera.position)
    wpp = 2 * pz * math.tan(float(camera.fov) / 2) / float(camera.image_height)
    iw, ih = float(camera.image_width), float(camera.image_height)

    def world(u: float, v: float) -> tuple[float, float]:
        return px + (u - 0.5) * iw * wpp, py - (v - 0.5) * ih * wpp

    (x0, y0), (x1, y1) = world(*lo), world(*hi)
    cx0, cx1 = sorted((math.floor(x0), math.floor(x1)))
    cy0, cy1 = sorted((math.floor(-y0), math.floor(-y1)))
    return [(x, y) for y in range(cy0, cy1 + 1) for x in range(cx0, cx1 + 1)]
