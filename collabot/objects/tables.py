"""Table families: rectangular, round, pedestal and trestle dining tables, and a pedestal desk.

Dimensions follow common furniture practice: dining height 0.72–0.78 m, desks 0.72–0.76 m
(EN 527), tops 22–45 mm of solid wood or 19–30 mm of particle board, legs 45–75 mm square.
Axes: x along the length, y across (+y is the front of a desk), z up; ``assemble`` recentres.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from collabot.objects.assembly import board, count, post, require
from collabot.objects.parts import BoxPart, CylinderPart, Part
from collabot.objects.registry import register

HARDWOOD_KG_M3 = (600.0, 750.0)  # walnut ~640, oak ~700, beech ~720
BOARD_KG_M3 = (650.0, 800.0)  # particle board ~650, MDF ~750, melamine-faced board ~800
WOOD_FRICTION = (0.6, 0.9)  # lacquered wood against rubber gripper pads


@register("table_rect", "table", {
    "top_length_m": (1.2, 1.6),  # 4–6 seats; longer solid tops pass the 60 kg two people carry
    "top_width_m": (0.75, 0.95),
    "top_thickness_m": (0.022, 0.035),
    "height_m": (0.72, 0.78),
    "leg_width_m": (0.045, 0.065),
    "leg_inset_m": (0.02, 0.08),  # leg's outer face to the top's edge
    "has_apron": (0.0, 1.0),
    "apron_height_m": (0.06, 0.10),
    "apron_thickness_m": (0.018, 0.025),
    "density_kg_m3": HARDWOOD_KG_M3,
    "friction": WOOD_FRICTION,
})
def table_rect(p: Mapping[str, float]) -> list[Part]:
    """Top on four square legs, optionally framed by apron boards between the legs under the top."""
    L, W, t, H = p["top_length_m"], p["top_width_m"], p["top_thickness_m"], p["height_m"]
    w, inset = p["leg_width_m"], p["leg_inset_m"]
    x_leg, y_leg = L / 2 - inset - w / 2, W / 2 - inset - w / 2
    parts: list[Part] = [board("top", (-L / 2, -W / 2, H - t), (L / 2, W / 2, H))]
    parts += _square_legs(x_leg, y_leg, w, H - t)
    if count(p["has_apron"]):
        a, h = p["apron_thickness_m"], p["apron_height_m"]
        require(a < w, "table_rect", "apron_thickness_m", "apron must be thinner than the legs")
        z = (H - t - h, H - t)
        for i, s in enumerate((-1.0, 1.0)):  # the aprons end on the legs' inner faces
            parts.append(board(f"apron_long{i}", (-x_leg + w / 2, s * y_leg - a / 2, z[0]),
                               (x_leg - w / 2, s * y_leg + a / 2, z[1])))
            parts.append(board(f"apron_short{i}", (s * x_leg - a / 2, -y_leg + w / 2, z[0]),
                               (s * x_leg + a / 2, y_leg - w / 2, z[1])))
    return parts


@register("table_round", "table", {
    "top_diameter_m": (0.9, 1.25),  # round dining tables for 4–6 seats
    "top_thickness_m": (0.028, 0.04),
    "height_m": (0.72, 0.78),
    "leg_width_m": (0.055, 0.075),
    "leg_inset_m": (0.08, 0.16),  # leg's outer face to the top's rim
    "density_kg_m3": HARDWOOD_KG_M3,
    "friction": WOOD_FRICTION,
})
def table_round(p: Mapping[str, float]) -> list[Part]:
    """Round top on four square legs on the diagonals, turned 45° so a face looks outward."""
    R, t, H, w = p["top_diameter_m"] / 2, p["top_thickness_m"], p["height_m"], p["leg_width_m"]
    rho = R - p["leg_inset_m"] - w / 2
    require(rho > w, "table_round", "leg_inset_m", "legs would meet under the top's centre")
    parts: list[Part] = [CylinderPart("top", np.array([0.0, 0.0, H - t / 2]), R, t / 2)]
    for k in range(4):
        angle = np.pi / 4 + k * np.pi / 2
        c, s = np.cos(angle), np.sin(angle)
        turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        center = np.array([rho * c, rho * s, (H - t) / 2])
        parts.append(BoxPart(f"leg{k}", center, np.array([w / 2, w / 2, (H - t) / 2]), turn))
    return parts


@register("table_pedestal", "table", {
    "top_size_m": (0.8, 1.05),  # diameter, or side of a square top
    "has_square_top": (0.0, 1.0),
    "top_thickness_m": (0.03, 0.045),
    "height_m": (0.72, 0.78),
    "column_radius_m": (0.06, 0.09),  # turned column 120–180 mm across
    "foot_length_m": (0.55, 0.75),  # each board of the cross foot
    "foot_width_m": (0.07, 0.10),
    "foot_height_m": (0.04, 0.07),
    "density_kg_m3": HARDWOOD_KG_M3,
    "friction": WOOD_FRICTION,
})
def table_pedestal(p: Mapping[str, float]) -> list[Part]:
    """Round or square top on a central column standing on a cross foot of two crossed boards."""
    S, t, H = p["top_size_m"], p["top_thickness_m"], p["height_m"]
    f, fw, fh = p["foot_length_m"], p["foot_width_m"], p["foot_height_m"]
    require(2 * p["column_radius_m"] < f, "table_pedestal", "foot_length_m", "foot shorter than the column")
    if count(p["has_square_top"]):
        top: Part = board("top", (-S / 2, -S / 2, H - t), (S / 2, S / 2, H))
    else:
        top = CylinderPart("top", np.array([0.0, 0.0, H - t / 2]), S / 2, t / 2)
    return [
        top,
        post("column", 0.0, 0.0, fh, H - t, p["column_radius_m"]),
        board("foot_x", (-f / 2, -fw / 2, 0.0), (f / 2, fw / 2, fh)),  # the two feet cross: shared volume
        board("foot_y", (-fw / 2, -f / 2, 0.0), (fw / 2, f / 2, fh)),
    ]


@register("table_trestle", "table", {
    "top_length_m": (1.5, 1.8),
    "top_width_m": (0.75, 0.9),
    "top_thickness_m": (0.025, 0.032),
    "height_m": (0.72, 0.78),
    "end_inset_m": (0.15, 0.30),  # trestle centre to the top's end
    "post_thickness_m": (0.04, 0.06),
    "post_width_m": (0.10, 0.15),
    "foot_length_m": (0.6, 0.75),
    "foot_width_m": (0.06, 0.08),
    "foot_height_m": (0.05, 0.08),
    "cleat_height_m": (0.03, 0.045),
    "stretcher_height_m": (0.08, 0.12),
    "stretcher_thickness_m": (0.03, 0.045),
    "stretcher_z_m": (0.25, 0.40),  # height of the stretcher's centre
    "density_kg_m3": (550.0, 700.0),  # pine ~550 to oak ~700
    "friction": WOOD_FRICTION,
})
def table_trestle(p: Mapping[str, float]) -> list[Part]:
    """Top on two trestle ends (foot, post, cleat under the top) joined by a stretcher."""
    L, W, t, H = p["top_length_m"], p["top_width_m"], p["top_thickness_m"], p["height_m"]
    pt, pw = p["post_thickness_m"], p["post_width_m"]
    fl, fw, fh, ch = p["foot_length_m"], p["foot_width_m"], p["foot_height_m"], p["cleat_height_m"]
    sh, st, sz = p["stretcher_height_m"], p["stretcher_thickness_m"], p["stretcher_z_m"]
    x_end = L / 2 - p["end_inset_m"]
    require(st < pw, "table_trestle", "stretcher_thickness_m", "stretcher must be narrower than the posts")
    require(fh < sz - sh / 2 and sz + sh / 2 < H - t - ch, "table_trestle", "stretcher_z_m",
            "stretcher must sit between the foot and the cleat")
    parts: list[Part] = [board("top", (-L / 2, -W / 2, H - t), (L / 2, W / 2, H))]
    for i, s in enumerate((-1.0, 1.0)):
        x = s * x_end
        parts += [
            board(f"foot{i}", (x - fw / 2, -fl / 2, 0.0), (x + fw / 2, fl / 2, fh)),
            board(f"post{i}", (x - pt / 2, -pw / 2, fh), (x + pt / 2, pw / 2, H - t - ch)),
            board(f"cleat{i}", (x - fw / 2, -fl / 2, H - t - ch), (x + fw / 2, fl / 2, H - t)),
        ]
    parts.append(board("stretcher", (-x_end + pt / 2, -st / 2, sz - sh / 2), (x_end - pt / 2, st / 2, sz + sh / 2)))
    return parts


@register("desk", "desk", {
    "top_length_m": (1.1, 1.5),
    "top_depth_m": (0.6, 0.75),
    "top_thickness_m": (0.019, 0.03),
    "height_m": (0.72, 0.76),  # EN 527 fixed-height desks
    "pedestal_width_m": (0.38, 0.45),
    "panel_thickness_m": (0.016, 0.019),  # 16/18/19 mm board
    "drawer_count": (2.0, 4.0),
    "leg_width_m": (0.04, 0.06),
    "has_pedestal_right": (0.0, 1.0),
    "density_kg_m3": BOARD_KG_M3,
    "friction": (0.5, 0.8),  # melamine faces are slicker than oiled wood
})
def desk(p: Mapping[str, float]) -> list[Part]:
    """Top over a drawer pedestal (hollow box of panels, drawer fronts) at one end and two legs at the other."""
    L, D, t, H = p["top_length_m"], p["top_depth_m"], p["top_thickness_m"], p["height_m"]
    pw, pt, w = p["pedestal_width_m"], p["panel_thickness_m"], p["leg_width_m"]
    drawers = count(p["drawer_count"])
    gap = 0.003  # between drawer fronts
    side = 1.0 if count(p["has_pedestal_right"]) else -1.0
    require(drawers >= 1, "desk", "drawer_count", "a pedestal needs at least one drawer")
    x0, x1 = sorted((side * L / 2, side * (L / 2 - pw)))  # the pedestal's outer faces
    z_top = H - t
    parts: list[Part] = [
        board("top", (-L / 2, -D / 2, z_top), (L / 2, D / 2, H)),
        board("pedestal_side0", (x0, -D / 2, 0.0), (x0 + pt, D / 2, z_top)),
        board("pedestal_side1", (x1 - pt, -D / 2, 0.0), (x1, D / 2, z_top)),
        board("pedestal_back", (x0 + pt, -D / 2, 0.0), (x1 - pt, -D / 2 + pt, z_top)),
        board("pedestal_bottom", (x0 + pt, -D / 2 + pt, 0.0), (x1 - pt, D / 2 - pt, pt)),
    ]
    front_height = (z_top - (drawers - 1) * gap) / drawers
    for k in range(drawers):
        z = k * (front_height + gap)
        parts.append(board(f"drawer_front{k}", (x0 + pt, D / 2 - pt, z), (x1 - pt, D / 2, z + front_height)))
    x_leg = -side * (L / 2 - 0.02 - w / 2)  # legs 20 mm in from the free end and the edges
    for i, s in enumerate((-1.0, 1.0)):
        y = s * (D / 2 - 0.02 - w / 2)
        parts.append(board(f"leg{i}", (x_leg - w / 2, y - w / 2, 0.0), (x_leg + w / 2, y + w / 2, z_top)))
    return parts


def _square_legs(x_leg: float, y_leg: float, w: float, height: float) -> list[Part]:
    """Four square legs of width ``w`` [m] centred at (±x_leg, ±y_leg), from the floor to ``height``."""
    return [
        board(f"leg{2 * ix + iy}", (sx * x_leg - w / 2, sy * y_leg - w / 2, 0.0),
              (sx * x_leg + w / 2, sy * y_leg + w / 2, height))
        for ix, sx in enumerate((-1.0, 1.0))
        for iy, sy in enumerate((-1.0, 1.0))
    ]
