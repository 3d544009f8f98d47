"""Storage families: bookcases, cabinets and crates, all hollow and built from panels or slats.

A hollow carcass weighs what its boards weigh, not what a solid block of its size would: an
0.8 × 0.3 × 1.8 m bookcase of 18 mm board at 700 kg/m³ is ~37 kg, a solid block ~300 kg.
Typical sizes: bookcases 0.8–1.0 m wide, 0.30–0.36 m deep, 1.6–2.1 m tall; sideboard
cabinets 0.7–1.0 m wide, 0.8–1.1 m tall; carcass board 16–22 mm, hardboard backs 4–8 mm;
crates of 14–18 mm softwood slats. Axes: x across the front, +y is the front, z up.
"""

from __future__ import annotations

from collections.abc import Mapping

from collabot.objects.assembly import board, count, require
from collabot.objects.parts import Part
from collabot.objects.registry import register
from collabot.objects.tables import BOARD_KG_M3

DOOR_GAP_M = 0.003  # between two doors


def _carcass(W: float, D: float, H: float, t: float, bt: float, plinth: float, front: float) -> list[Part]:
    """Open-fronted box: two sides, top, bottom raised on a plinth board, back panel.

    ``front`` [m] is the depth left in front of the carcass for doors (0 for an open bookcase).
    """
    y0, y1 = -D / 2 + bt, D / 2 - front  # the sides' back and front edges
    return [
        board("back", (-W / 2, -D / 2, 0.0), (W / 2, y0, H)),
        board("side0", (-W / 2, y0, 0.0), (-W / 2 + t, y1, H)),
        board("side1", (W / 2 - t, y0, 0.0), (W / 2, y1, H)),
        board("top", (-W / 2 + t, y0, H - t), (W / 2 - t, y1, H)),
        board("bottom", (-W / 2 + t, y0, plinth), (W / 2 - t, y1, plinth + t)),
        board("plinth", (-W / 2 + t, y1 - t, 0.0), (W / 2 - t, y1, plinth)),  # kick board under the bottom
    ]


def _shelves(W: float, y0: float, y1: float, t: float, z0: float, z1: float, n: int) -> list[Part]:
    """``n`` boards of thickness ``t`` [m] spaced evenly between heights ``z0`` and ``z1`` [m]."""
    gap = (z1 - z0 - n * t) / (n + 1)
    return [
        board(f"shelf{k}", (-W / 2 + t, y0, z0 + (k + 1) * gap + k * t), (W / 2 - t, y1, z0 + (k + 1) * (gap + t)))
        for k in range(n)
    ]


@register("shelf", "shelf", {
    "width_m": (0.8, 1.0),
    "depth_m": (0.30, 0.36),
    "height_m": (1.6, 2.1),
    "panel_thickness_m": (0.018, 0.022),
    "back_thickness_m": (0.004, 0.008),
    "plinth_height_m": (0.04, 0.08),
    "shelf_count": (2.0, 5.0),
    "density_kg_m3": BOARD_KG_M3,
    "friction": (0.5, 0.8),
})
def shelf(p: Mapping[str, float]) -> list[Part]:
    """Bookcase: sides, top, bottom on a plinth, back panel and 2–5 evenly spaced shelves."""
    W, D, H, t, bt = p["width_m"], p["depth_m"], p["height_m"], p["panel_thickness_m"], p["back_thickness_m"]
    plinth, n = p["plinth_height_m"], count(p["shelf_count"])
    require(H - t - (plinth + t) - n * t > 0.15 * (n + 1), "shelf", "shelf_count",
            f"{n} shelves leave under 0.15 m between boards")
    return [*_carcass(W, D, H, t, bt, plinth, 0.0), *_shelves(W, -D / 2 + bt, D / 2, t, plinth + t, H - t, n)]


@register("cabinet", "cabinet", {
    "width_m": (0.7, 1.0),
    "depth_m": (0.45, 0.58),
    "height_m": (0.8, 1.1),
    "panel_thickness_m": (0.016, 0.02),
    "back_thickness_m": (0.004, 0.008),
    "door_thickness_m": (0.016, 0.02),
    "plinth_height_m": (0.05, 0.10),
    "door_count": (1.0, 2.0),
    "shelf_count": (0.0, 2.0),
    "density_kg_m3": BOARD_KG_M3,
    "friction": (0.5, 0.8),
})
def cabinet(p: Mapping[str, float]) -> list[Part]:
    """Closed cabinet: carcass, 0–2 inner shelves and one or two overlay doors above the plinth."""
    W, D, H, t, bt = p["width_m"], p["depth_m"], p["height_m"], p["panel_thickness_m"], p["back_thickness_m"]
    dt, plinth = p["door_thickness_m"], p["plinth_height_m"]
    doors, n = count(p["door_count"]), count(p["shelf_count"])
    require(doors in (1, 2), "cabinet", "door_count", f"a cabinet has one or two doors, got {doors}")
    parts = [*_carcass(W, D, H, t, bt, plinth, dt), *_shelves(W, -D / 2 + bt, D / 2 - dt, t, plinth + t, H - t, n)]
    door_width = (W - (doors - 1) * DOOR_GAP_M) / doors
    for k in range(doors):
        x = -W / 2 + k * (door_width + DOOR_GAP_M)
        parts.append(board(f"door{k}", (x, D / 2 - dt, plinth), (x + door_width, D / 2, H)))
    return parts


@register("crate", "crate", {
    "length_m": (0.5, 0.8),
    "width_m": (0.35, 0.55),
    "height_m": (0.25, 0.42),
    "slat_thickness_m": (0.014, 0.018),
    "slat_width_m": (0.06, 0.09),
    "slat_count": (2.0, 4.0),  # per wall
    "bottom_slat_count": (3.0, 6.0),
    "post_width_m": (0.025, 0.04),  # square corner battens inside the walls
    "density_kg_m3": (450.0, 550.0),  # spruce/pine
    "friction": (0.6, 0.9),  # rough sawn softwood
})
def crate(p: Mapping[str, float]) -> list[Part]:
    """Open-top crate: slatted walls nailed to corner battens, a slatted bottom between the walls.

    Wall slats are spread over the height; when they would overlap they close up into a solid
    wall (slat height = height / count), as a panel crate.
    """
    L, W, H, st = p["length_m"], p["width_m"], p["height_m"], p["slat_thickness_m"]
    n, nb, pw = count(p["slat_count"]), count(p["bottom_slat_count"]), p["post_width_m"]
    require(n >= 1, "crate", "slat_count", "walls need at least one slat")
    require(nb >= 1, "crate", "bottom_slat_count", "the bottom needs at least one slat")
    inner = W - 2 * st - 2 * pw  # bottom slats lie between the battens
    require(inner > 0.0, "crate", "post_width_m", "corner battens fill the crate's width")
    sw = min(p["slat_width_m"], H / n)
    bw = min(p["slat_width_m"], inner / nb)
    parts: list[Part] = []
    for k in range(n):
        z = k * (H - sw) / (n - 1) if n > 1 else H - sw
        for i, s in enumerate((-1.0, 1.0)):
            parts.append(board(f"side{i}_slat{k}", (-L / 2, s * W / 2 - st / 2 - s * st / 2, z),
                               (L / 2, s * W / 2 + st / 2 - s * st / 2, z + sw)))
            parts.append(board(f"end{i}_slat{k}", (s * L / 2 - st / 2 - s * st / 2, -W / 2 + st, z),
                               (s * L / 2 + st / 2 - s * st / 2, W / 2 - st, z + sw)))
    for ix, sx in enumerate((-1.0, 1.0)):
        for iy, sy in enumerate((-1.0, 1.0)):
            x, y = sx * (L / 2 - st - pw / 2), sy * (W / 2 - st - pw / 2)
            parts.append(board(f"batten{2 * ix + iy}", (x - pw / 2, y - pw / 2, 0.0), (x + pw / 2, y + pw / 2, H)))
    for k in range(nb):
        y = -inner / 2 + bw / 2 + (k * (inner - bw) / (nb - 1) if nb > 1 else (inner - bw) / 2)
        parts.append(board(f"bottom_slat{k}", (-L / 2 + st, y - bw / 2, 0.0), (L / 2 - st, y + bw / 2, st)))
    return parts
