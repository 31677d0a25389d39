"""The board drawn top-down in one client's viser scene.

World coordinates: cell ``(x, y)`` has its centre at ``(x + 0.5, -(y + 0.5))``
so north is up on screen. The floor, the walls and the target fill are one
image texture (a few pixels per cell), which keeps a 120x120 board as fast as
a small one in software WebGL. Tiles, glue marks and bonds are three batched
meshes whose positions are updated together, so motion costs one message per
frame whatever the number of tiles.
"""

from __future__ import annotations

import html
from dataclasses import dataclass

import numpy as np
import viser

from tiltcore.model import Instance
from tiltcore.render import (BOND, EDGE, GLUE_PALETTE, GRID, HALO, HALO_FROM, SEED, TARGET_FILL, TARGET_LINE,
                             TILE_PALETTE, WALL, FLOOR, palette_color)
from tiltcore.sim import Frame

# -- colours: the renderer's, so pictures and the scene agree ---------------------

SINGLE = (196, 200, 206)


def hex_color(rgb: tuple[int, int, int]) -> str:
    return "#%02x%02x%02x" % rgb


# viser's renderer tone-maps lit materials (three.js ACES filmic) while images
# are drawn as they are, so a tile given colour c would show darker and greyer
# than the same c in the legend. We light the tiles with one ambient light and
# hand viser the albedo that the tone mapping turns back into c.
AMBIENT = 8.0
_ACES_IN = np.array([[0.59719, 0.35458, 0.04823], [0.07600, 0.90834, 0.01566], [0.02840, 0.13383, 0.83777]])
_ACES_OUT = np.array([[1.60475, -0.53108, -0.07367], [-0.10208, 1.10813, -0.00605], [-0.00327, -0.07276, 1.07602]])


def _srgb_to_linear(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def albedo(rgb: np.ndarray | tuple, intensity: float = AMBIENT) -> np.ndarray:
    """The colour to give a mesh so that it shows as ``rgb`` under the ambient light."""
    d = np.asarray(rgb, dtype=np.float64).reshape(-1, 3) / 255.0
    u = _srgb_to_linear(d) @ np.linalg.inv(_ACES_OUT).T
    u = np.clip(u, 0.0, 0.995)
    # Invert the RRT/ODT fit u = (v^2 + a v - b) / (c v^2 + e v + f) for v >= 0.
    a, b, c, e, f = 0.0245786, 0.000090537, 0.983729, 0.4329510, 0.238081
    qa, qb, qc = 1 - u * c, a - u * e, -(b + u * f)
    v = (-qb + np.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
    w = v @ np.linalg.inv(_ACES_IN).T
    # Three.js scales by 1/0.6 before the fit; ambient light adds intensity * albedo / pi.
    out = w * 0.6 * np.pi / intensity
    return np.clip(np.rint(out * 255), 0, 255).astype(np.uint8)


# -- geometry --------------------------------------------------------------------


def box_mesh(sx: float, sy: float, sz: float, z0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and outward-facing triangles of an axis-aligned box standing on ``z0``."""
    x, y = sx / 2, sy / 2
    v = np.array(
        [[-x, -y, z0], [x, -y, z0], [x, y, z0], [-x, y, z0],
         [-x, -y, z0 + sz], [x, -y, z0 + sz], [x, y, z0 + sz], [-x, y, z0 + sz]],
        dtype=np.float32,
    )
    f = np.array(
        [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
         [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]],
        dtype=np.uint32,
    )
    return v, f


def disk_mesh(radius: float, z: float, sides: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """A flat disk facing up (+z)."""
    a = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    rim = np.stack([radius * np.cos(a), radius * np.sin(a), np.full(sides, z)], axis=1)
    v = np.vstack([[0.0, 0.0, z], rim]).astype(np.float32)
    f = np.array([[0, 1 + i, 1 + (i + 1) % sides] for i in range(sides)], dtype=np.uint32)
    return v, f


def ring_mesh(inner: float, outer: float, z: float, sides: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """A flat ring facing up (+z)."""
    a = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    rim = [np.stack([r * np.cos(a), r * np.sin(a), np.full(sides, z)], axis=1) for r in (inner, outer)]
    v = np.vstack(rim).astype(np.float32)
    f = []
    for i in range(sides):
        j = (i + 1) % sides
        f += [[i, sides + i, sides + j], [i, sides + j, j]]
    return v, np.array(f, dtype=np.uint32)


def floor_image(instance: Instance, max_pixels: int = 2048) -> np.ndarray:
    """The board as an RGB image, row 0 at the north edge: walls, floor, grid, target."""
    board = instance.board
    side = max(board.width, board.height)
    ppc = int(max(2, min(64, max_pixels // side)))
    cells = np.empty((board.height, board.width, 3), dtype=np.uint8)
    cells[:] = FLOOR
    for x, y in instance.target:
        cells[y, x] = TARGET_FILL
    cells[board.blocked] = WALL
    img = np.repeat(np.repeat(cells, ppc, axis=0), ppc, axis=1)
    if side <= 64 and ppc >= 8:  # grid lines between open cells (too fine to see on larger boards)
        open_px = np.repeat(np.repeat(~board.blocked, ppc, axis=0), ppc, axis=1)
        line = np.zeros(img.shape[:2], dtype=bool)
        for k in range(max(1, ppc // 24)):
            line[k::ppc, :] = True
            line[:, k::ppc] = True
        img[line & open_px] = GRID
    return img


def target_outline(instance: Instance) -> np.ndarray:
    """Line segments (N, 2, 3) along the border of the target cells."""
    cells = set(instance.target)
    segs = []
    for x, y in cells:
        wx, wy = float(x), -float(y)
        if (x, y - 1) not in cells:
            segs.append([[wx, wy, 0], [wx + 1, wy, 0]])
        if (x, y + 1) not in cells:
            segs.append([[wx, wy - 1, 0], [wx + 1, wy - 1, 0]])
        if (x - 1, y) not in cells:
            segs.append([[wx, wy, 0], [wx, wy - 1, 0]])
        if (x + 1, y) not in cells:
            segs.append([[wx + 1, wy, 0], [wx + 1, wy - 1, 0]])
    return np.array(segs, dtype=np.float32)


# -- the scene ------------------------------------------------------------------------

TILE_SIZE = 0.86
EDGE_SIZE = 0.96
# Edge order N, E, S, W; world offsets of a glue mark and its size (x, y, z).
_MARK_OFFSET = {0: (0.0, 0.32), 1: (0.32, 0.0), 2: (0.0, -0.32), 3: (-0.32, 0.0)}
_MARK_SCALE = {0: (0.56, 0.12, 0.03), 1: (0.12, 0.56, 0.03), 2: (0.56, 0.12, 0.03), 3: (0.12, 0.56, 0.03)}
# Bond slots: one to the east and one to the south of every tile.
_BOND_OFFSET = {1: (0.5, 0.0), 2: (0.0, -0.5)}
_BOND_SCALE = {1: (0.36, 0.2, 0.05), 2: (0.2, 0.36, 0.05)}


@dataclass(frozen=True)
class Bond:
    """A bond slot: tile ``tile`` to its east (``edge`` 1) or south (``edge`` 2) neighbour."""

    tile: int
    edge: int


def bonds_of(instance: Instance, frame: Frame) -> set[Bond]:
    """Adjacent tile pairs of one polyomino whose facing glues stick."""
    rules = instance.glue_rules
    at = {xy: i for i, xy in enumerate(frame.xy)}
    group = {}
    for g, members in enumerate(frame.polyominoes):
        for i in members:
            group[i] = g
    out = set()
    for i, (x, y) in enumerate(frame.xy):
        gi = instance.tiles[i].glues
        for edge, (dx, dy), facing in ((1, (1, 0), 3), (2, (0, 1), 0)):
            j = at.get((x + dx, y + dy))
            if j is None or group.get(i) != group.get(j):
                continue
            if rules.sticks(gi[edge], instance.tiles[j].glues[facing]):
                out.add(Bond(i, edge))
    return out


class BoardScene:
    """Draws one instance into one client's scene and moves its tiles."""

    def __init__(self, client: viser.ClientHandle, instance: Instance, prefix: str = "/board", offset: float = 0.0):
        self.client = client
        self.instance = instance
        self.prefix = prefix
        self.offset = float(offset)  # world x of the board's west edge (boards side by side when comparing)
        self.color_by = "glue type"
        tiles = instance.tiles
        self.n = len(tiles)
        self.kinds = list(dict.fromkeys(t.glues for t in tiles))
        labels = sorted({g for t in tiles for g in t.glues if g is not None})
        self.glue_colors = {g: palette_color(GLUE_PALETTE, i) for i, g in enumerate(labels)}
        self.kind_colors = {k: palette_color(TILE_PALETTE, i) for i, k in enumerate(self.kinds)}
        self.marks = [(i, e) for i, t in enumerate(tiles) for e in range(4) if t.glues[e] is not None]
        self.bond_slots = [Bond(i, e) for i in range(self.n) for e in (1, 2)]
        # Where marks and bond bars sit relative to their tile, as arrays for fast updates.
        self._mark_tile = np.array([i for i, _ in self.marks], dtype=np.int64)
        self._mark_offset = np.array([_MARK_OFFSET[e] for _, e in self.marks], dtype=np.float32).reshape(-1, 2)
        self._bond_tile = np.array([b.tile for b in self.bond_slots], dtype=np.int64)
        self._bond_offset = np.array([_BOND_OFFSET[b.edge] for b in self.bond_slots], dtype=np.float32).reshape(-1, 2)
        self._bonds: set[Bond] = set()
        self._frame: Frame | None = None
        self._handles: list = []
        # Height of one drawing layer (floor, target line, tile top, glue marks,
        # bonds, seed). It grows with the board, so the layers stay apart in the
        # depth buffer when the camera is far away; the narrow field of view
        # keeps the parallax below a pixel or two.
        side = max(instance.board.width, instance.board.height)
        self.layer = max(0.03, 0.004 * side)
        self._draw()

    # -- building -----------------------------------------------------------------
    def _draw(self) -> None:
        scene, inst, p = self.client.scene, self.instance, self.prefix
        w, h = inst.board.width, inst.board.height
        img = np.flipud(floor_image(inst)).copy()  # the texture's first row is drawn at -y
        self._handles.append(
            scene.add_image(f"{p}/floor", img, float(w), float(h), position=(self.offset + w / 2, -h / 2, 0.0),
                            format="png", cast_shadow=False, receive_shadow=False)
        )
        outline = target_outline(inst)
        outline[:, :, 2] = self.layer
        outline[:, :, 0] += self.offset
        self._handles.append(
            scene.add_line_segments(f"{p}/target", outline, TARGET_LINE, thickness=0.09)
        )
        if self.n == 0:
            self.tiles = self.edges = self.halos = self.glues = self.bonds = self.seed = None
            return
        ident = np.tile(np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32), (self.n, 1))
        zero = np.zeros((self.n, 3), dtype=np.float32)
        top = 3 * self.layer
        v, f = box_mesh(TILE_SIZE, TILE_SIZE, top)
        self.tiles = scene.add_batched_meshes_simple(
            f"{p}/tiles", v, f, ident, zero, batched_colors=self._tile_colors(None),
            cast_shadow=False, receive_shadow=False, lod="off",
        )
        self._handles.append(self.tiles)
        # A dark rim under each tile keeps pale tiles apart from the pale floor.
        ev, ef = box_mesh(EDGE_SIZE, EDGE_SIZE, 2 * self.layer)
        self.edges = scene.add_batched_meshes_simple(
            f"{p}/tile_edges", ev, ef, ident, zero, batched_colors=albedo(EDGE)[0],
            cast_shadow=False, receive_shadow=False, lod="off",
        )
        self._handles.append(self.edges)
        self.halos = None
        if max(inst.board.width, inst.board.height) >= HALO_FROM:
            hv, hf = ring_mesh(1.3, 2.1, 2 * self.layer)
            self.halos = scene.add_batched_meshes_simple(
                f"{p}/halos", hv, hf, ident, zero, batched_colors=albedo(HALO)[0],
                cast_shadow=False, receive_shadow=False, lod="off",
            )
            self._handles.append(self.halos)
        ub, uf = box_mesh(1.0, 1.0, 1.0, -0.5)
        self.glues = None
        if self.marks:
            m = len(self.marks)
            self.glues = scene.add_batched_meshes_simple(
                f"{p}/glues", ub, uf, ident[:1].repeat(m, 0), np.zeros((m, 3), np.float32),
                batched_scales=np.array([_MARK_SCALE[e] for _, e in self.marks], np.float32),
                batched_colors=albedo([self.glue_colors[self.instance.tiles[i].glues[e]] for i, e in self.marks]),
                cast_shadow=False, receive_shadow=False, lod="off",
            )
            self._handles.append(self.glues)
        b = len(self.bond_slots)
        self.bonds = scene.add_batched_meshes_simple(
            f"{p}/bonds", ub, uf, ident[:1].repeat(b, 0), np.zeros((b, 3), np.float32),
            batched_scales=np.zeros((b, 3), np.float32), batched_colors=albedo(BOND)[0],
            cast_shadow=False, receive_shadow=False, lod="off",
        )
        self._handles.append(self.bonds)
        self.seed = None
        seed = next((i for i, t in enumerate(inst.tiles) if t.fixed), None)
        if seed is not None:
            dv, df = disk_mesh(0.17, 6 * self.layer)
            self.seed_index = seed
            self.seed = scene.add_mesh_simple(f"{p}/seed", dv, df, color=tuple(int(c) for c in albedo(SEED)[0]), cast_shadow=False, receive_shadow=False)
            self._handles.append(self.seed)

    def remove(self) -> None:
        """Take the board out of the scene (before another one is drawn)."""
        remove_handles(self._handles)

    # -- colours -------------------------------------------------------------------
    def _tile_colors(self, frame: Frame | None) -> np.ndarray:
        if self.color_by == "polyomino" and frame is not None:
            out = np.empty((self.n, 3), np.uint8)
            out[:] = SINGLE
            big = [g for g in frame.polyominoes if len(g) > 1]
            for g in big:
                # A polyomino's colour follows its lowest tile index, so it stays put while it grows.
                out[list(g)] = palette_color(TILE_PALETTE, min(g) % 37)
            return albedo(out)
        return albedo([self.kind_colors[t.glues] for t in self.instance.tiles])

    def set_color_by(self, mode: str) -> None:
        """Colour tiles by ``"glue type"`` or by ``"polyomino"``."""
        self.color_by = mode
        if self.tiles is not None:
            self.tiles.batched_colors = self._tile_colors(self._frame)

    # -- motion --------------------------------------------------------------------------
    def place(self, xy: np.ndarray) -> None:
        """Put the tiles (and their marks and bonds) at board positions ``xy`` (n, 2), floats allowed."""
        if self.tiles is None:
            return
        z = self.layer
        world = np.empty((self.n, 3), np.float32)
        world[:, 0] = xy[:, 0] + 0.5 + self.offset
        world[:, 1] = -(xy[:, 1] + 0.5)
        world[:, 2] = 0.0
        with self.client.atomic():
            self.tiles.batched_positions = world
            self.edges.batched_positions = world
            if self.halos is not None:
                self.halos.batched_positions = world
            if self.glues is not None:
                pos = world[self._mark_tile]
                pos[:, :2] += self._mark_offset
                pos[:, 2] = 4 * z
                self.glues.batched_positions = pos
            pos = world[self._bond_tile]
            pos[:, :2] += self._bond_offset
            pos[:, 2] = 5 * z
            self.bonds.batched_positions = pos
            if self.seed is not None:
                self.seed.position = tuple(float(c) for c in world[self.seed_index])

    def set_bonds(self, bonds: set[Bond]) -> None:
        """Show exactly these bonds."""
        if self.bonds is None or bonds == self._bonds:
            return
        self._bonds = set(bonds)
        scales = np.array([_BOND_SCALE[s.edge] if s in bonds else (0.0, 0.0, 0.0) for s in self.bond_slots], np.float32)
        self.bonds.batched_scales = scales

    def show(self, frame: Frame) -> None:
        """Snap to a configuration: positions, bonds and (by polyomino) colours."""
        self._frame = frame
        self.place(np.array(frame.xy, dtype=np.float32).reshape(-1, 2))
        self.set_bonds(bonds_of(self.instance, frame))
        if self.color_by == "polyomino" and self.tiles is not None:
            self.tiles.batched_colors = self._tile_colors(frame)

    # -- camera and legend ---------------------------------------------------------------
    def fit_camera(self, panel_px: int = 340, width: float | None = None) -> None:
        """Look straight down at the whole board, leaving room for the control panel.

        ``width`` widens the view eastwards from x = 0 (two boards side by side).
        """
        fit_camera(self.client, self.instance.board.width if width is None else width,
                   self.instance.board.height, panel_px)

    def legend_html(self) -> str:
        """A small key to the drawing: glues, tile colours, seed, target, bonds, walls."""
        def swatch(rgb, shape="square"):
            radius = "50%" if shape == "dot" else "2px"
            return (f'<span style="display:inline-block;width:0.9em;height:0.9em;border-radius:{radius};'
                    f'background:{hex_color(rgb)};vertical-align:-0.1em;margin-right:0.3em;border:1px solid #0003"></span>')
        rows = []
        if self.glue_colors:
            marks = " ".join(f"{swatch(c)}{html.escape(g)}" for g, c in self.glue_colors.items())
            rows.append(f"<b>Glues</b> (edge marks): {marks}")
        rules = self.instance.glue_rules
        pairs = ", ".join(f"{html.escape(a)}–{html.escape(b)}" for a, b in rules.sorted_pairs())
        sticks = pairs or "none listed"
        if rules.reflexive:
            sticks += "; equal labels stick"
        rows.append(f"<b>Sticks</b>: {sticks}")
        if self.color_by == "polyomino":
            rows.append(f"<b>Tiles</b>: one colour per polyomino; {swatch(SINGLE)}single tile")
        else:
            def name(k):
                return "·".join("–" if g is None else html.escape(g) for g in k)
            kinds = " ".join(f"{swatch(self.kind_colors[k])}{name(k)}" for k in self.kinds[:12])
            more = f" and {len(self.kinds) - 12} more" if len(self.kinds) > 12 else ""
            rows.append(f"<b>Tile types</b> (glues N·E·S·W): {kinds}{more}")
        extras = [f"{swatch(TARGET_FILL)}<span style='color:{hex_color(TARGET_LINE)}'>▭</span> target",
                  f"{swatch(BOND)}bond", f"{swatch(WALL)}wall"]
        if self.seed is not None:
            extras.insert(0, f"{swatch(SEED, 'dot')}seed (fixed)")
        if self.halos is not None:
            extras.append(f"<span style='color:{hex_color(HALO)}'>◯</span> marks each tile on large boards")
        rows.append(" &nbsp; ".join(extras))
        return "<div style='font-size:0.8em;line-height:1.6'>" + "<br>".join(rows) + "</div>"


def remove_handles(handles: list) -> None:
    """Take these scene nodes out of the scene (those gone with the client already too) and empty the list."""
    for handle in handles:
        try:
            handle.remove()
        except Exception:  # already gone with the client
            pass
    handles.clear()


def fit_camera(client: viser.ClientHandle, w: float, h: float, panel_px: int = 340) -> None:
    """Point the client's camera straight down at the area x in [0, w], y in [-h, 0], beside the panel."""
    cam = client.camera
    fov = 0.2  # narrow, so the view is nearly orthographic
    px_w = max(int(getattr(cam, "image_width", 0) or 1200), 400)
    px_h = max(int(getattr(cam, "image_height", 0) or 800), 300)
    usable = max(px_w - panel_px, px_w * 0.5)
    t = np.tan(fov / 2)
    # Distance so the board fits the height and the usable width, with a margin.
    d_h = (h / 2) / t
    d_w = (w / 2) / (t * usable / px_h)
    d = 1.08 * max(d_h, d_w)
    world_per_px = 2 * d * t / px_h
    cx = w / 2 + (px_w - usable) / 2 * world_per_px
    cy = -h / 2
    cam.fov = fov
    cam.far = 4 * d
    cam.near = d / 30
    cam.up_direction = (0.0, 1.0, 0.0)
    cam.position = (cx, cy, d)
    cam.look_at = (cx, cy, 0.0)  # last: setting the position drags look_at along
