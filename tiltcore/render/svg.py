"""SVG pictures: a configuration written as vector text, for papers.

Everything is in cell units: one rectangle per run of wall cells in a row,
one per target cell, one group (``<g class="tile">``) per tile and one
rectangle per bond. Same colours and proportions as the raster pictures,
but no pixels, so it needs nothing from :mod:`.raster`.
"""

from __future__ import annotations

from typing import Sequence
from xml.sax.saxutils import escape, quoteattr

from ..model import Instance
from .bonds import configuration
from .style import (_BODY, _BOND_LONG, _BOND_SHORT, _HALO_IN, _HALO_OUT, _LINE, _MARK_AT, _MARK_LONG, _MARK_SHORT,
                    _RIM, _SEED_R, BOND, EDGE, FLOOR, GRID, HALO, HALO_FROM, SEED, TARGET_FILL, TARGET_LINE, WALL,
                    Colours, _hex, cell_size)

def board_svg(instance: Instance, xy: Sequence[Sequence[int]] | None = None, width: int | None = None) -> str:
    """A configuration as an SVG document (vector, in cell units; for papers).

    One ``rect`` per run of wall cells in a row and per target cell, one
    ``<g class="tile">`` per tile (rim, top, glue marks, seed dot), one
    ``rect`` per bond. ``width`` sets the nominal size in pixels (default 800).
    """
    pos, east, south, _ = configuration(instance, xy)
    b = instance.board
    p = cell_size(instance, width)
    col = Colours.of(instance)
    out: list[str] = []
    w = out.append
    name = instance.name or "tilt board"
    w('<?xml version="1.0" encoding="UTF-8"?>\n')
    w(f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" viewBox="0 0 {b.width} {b.height}" '
      f'width="{b.width * p}" height="{b.height * p}" shape-rendering="crispEdges">\n')
    w(f"<title>{escape(name)}</title>\n")
    w(f'<rect class="floor" x="0" y="0" width="{b.width}" height="{b.height}" fill="{_hex(FLOOR)}"/>\n')
    w(f'<g class="target" fill="{_hex(TARGET_FILL)}">\n')
    for x, y in sorted(instance.target, key=lambda c: (c[1], c[0])):
        w(f'<rect x="{x}" y="{y}" width="1" height="1"/>\n')
    w("</g>\n")
    if max(b.width, b.height) <= 64:
        d = " ".join(f"M{x} 0V{b.height}" for x in range(1, b.width)) + " " + " ".join(f"M0 {y}H{b.width}" for y in range(1, b.height))
        w(f'<path class="grid" d="{d.strip()}" stroke="{_hex(GRID)}" stroke-width="0.03" fill="none"/>\n')
    w(f'<g class="walls" fill="{_hex(WALL)}">\n')
    for y in range(b.height):
        row = b.blocked[y]
        x = 0
        while x < b.width:
            if row[x]:
                x0 = x
                while x < b.width and row[x]:
                    x += 1
                w(f'<rect x="{x0}" y="{y}" width="{x - x0}" height="1"/>\n')
            else:
                x += 1
    w("</g>\n")
    target = instance.target_set
    segs = []
    for x, y in sorted(target):
        if (x, y - 1) not in target:
            segs.append(f"M{x} {y}H{x + 1}")
        if (x, y + 1) not in target:
            segs.append(f"M{x} {y + 1}H{x + 1}")
        if (x - 1, y) not in target:
            segs.append(f"M{x} {y}V{y + 1}")
        if (x + 1, y) not in target:
            segs.append(f"M{x + 1} {y}V{y + 1}")
    if segs:
        w(f'<path class="target-outline" d="{" ".join(segs)}" stroke="{_hex(TARGET_LINE)}" stroke-width="{_LINE}" '
          'fill="none" stroke-linecap="square"/>\n')
    halo = max(b.width, b.height) >= HALO_FROM
    if halo and len(pos):
        r, sw = (_HALO_IN + _HALO_OUT) / 2, _HALO_OUT - _HALO_IN
        w(f'<g class="halos" fill="none" stroke="{_hex(HALO)}" stroke-width="{sw:g}">\n')
        for x, y in pos:
            w(f'<circle cx="{x + 0.5:g}" cy="{y + 0.5:g}" r="{r:g}"/>\n')
        w("</g>\n")
    w('<g class="tiles">\n')
    rim0, body0 = (1 - _RIM) / 2, (1 - _BODY) / 2
    marks = [
        (0.5 - _MARK_LONG / 2, 0.5 - _MARK_AT - _MARK_SHORT / 2, _MARK_LONG, _MARK_SHORT),
        (0.5 + _MARK_AT - _MARK_SHORT / 2, 0.5 - _MARK_LONG / 2, _MARK_SHORT, _MARK_LONG),
        (0.5 - _MARK_LONG / 2, 0.5 + _MARK_AT - _MARK_SHORT / 2, _MARK_LONG, _MARK_SHORT),
        (0.5 - _MARK_AT - _MARK_SHORT / 2, 0.5 - _MARK_LONG / 2, _MARK_SHORT, _MARK_LONG),
    ]
    for i, (t, (x, y)) in enumerate(zip(instance.tiles, pos)):
        glues = ",".join(g if g is not None else "-" for g in t.glues)
        w(f'<g class="tile{" seed" if t.fixed else ""}" id="tile-{i}" data-glues={quoteattr(glues)} '
          f'transform="translate({x} {y})">\n')
        w(f'<rect x="{rim0:g}" y="{rim0:g}" width="{_RIM:g}" height="{_RIM:g}" fill="{_hex(EDGE)}"/>\n')
        w(f'<rect x="{body0:g}" y="{body0:g}" width="{_BODY:g}" height="{_BODY:g}" '
          f'fill="{_hex(col.kind_rgb[int(col.kind_of[i])])}"/>\n')
        for e, g in enumerate(t.glues):
            if g is not None:
                mx, my, mw, mh = marks[e]
                w(f'<rect class="glue" x="{mx:g}" y="{my:g}" width="{mw:g}" height="{mh:g}" fill="{_hex(col.glue_rgb[g])}"/>\n')
        if t.fixed:
            w(f'<circle cx="0.5" cy="0.5" r="{_SEED_R:g}" fill="{_hex(SEED)}"/>\n')
        w("</g>\n")
    w("</g>\n")
    w(f'<g class="bonds" fill="{_hex(BOND)}">\n')
    for i, (x, y) in enumerate(pos):
        if east[i]:
            w(f'<rect x="{x + 1 - _BOND_LONG / 2:g}" y="{y + 0.5 - _BOND_SHORT / 2:g}" width="{_BOND_LONG:g}" height="{_BOND_SHORT:g}"/>\n')
        if south[i]:
            w(f'<rect x="{x + 0.5 - _BOND_SHORT / 2:g}" y="{y + 1 - _BOND_LONG / 2:g}" width="{_BOND_SHORT:g}" height="{_BOND_LONG:g}"/>\n')
    w("</g>\n</svg>\n")
    return "".join(out)
