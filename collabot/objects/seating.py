"""Seating families: chairs (solid or slatted back), armchairs, benches and stools.

Typical dimensions (BS EN 1729 / EN 12520 and catalogue ranges): seat height 0.42–0.48 m
(bar stools up to 0.76 m), dining-chair seats 0.40–0.48 m wide and deep, backs rising
0.35–0.50 m above the seat, armrests 0.18–0.25 m above it, legs 30–45 mm square.
Axes: x across the seat, +y towards the front, z up.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from collabot.objects.assembly import board, count, require
from collabot.objects.parts import CylinderPart, Part
from collabot.objects.registry import register
from collabot.objects.tables import HARDWOOD_KG_M3, WOOD_FRICTION

_CHAIR_BASE = {
    "seat_width_m": (0.40, 0.48),
    "seat_depth_m": (0.40, 0.46),
    "seat_thickness_m": (0.018, 0.03),
    "seat_height_m": (0.42, 0.48),
    "leg_width_m": (0.03, 0.045),
    "back_height_m": (0.35, 0.48),  # back top 0.77–0.96 m above the floor
    "stretcher_z_m": (0.12, 0.20),  # side stretchers between front and back legs
    "density_kg_m3": HARDWOOD_KG_M3,
    "friction": WOOD_FRICTION,
}


def _chair_frame(p: Mapping[str, float]) -> tuple[list[Part], dict[str, float]]:
    """Seat, four legs, two back posts above the rear legs and two side stretchers.

    Returns the parts and the frame's key coordinates: ``x_in`` (inner face of the posts),
    ``y_post`` (the posts' centre line), ``seat_top`` and ``back_top`` [m].
    """
    Ws, Ds, ts, Hs = p["seat_width_m"], p["seat_depth_m"], p["seat_thickness_m"], p["seat_height_m"]
    w = p["leg_width_m"]
    top = Hs + p["back_height_m"]
    x_leg, y_leg = Ws / 2 - w / 2, Ds / 2 - w / 2  # legs flush with the seat's edges
    parts: list[Part] = [board("seat", (-Ws / 2, -Ds / 2, Hs - ts), (Ws / 2, Ds / 2, Hs))]
    for i, sx in enumerate((-1.0, 1.0)):
        x = sx * x_leg
        parts += [
            board(f"leg_front{i}", (x - w / 2, y_leg - w / 2, 0.0), (x + w / 2, y_leg + w / 2, Hs - ts)),
            board(f"leg_rear{i}", (x - w / 2, -y_leg - w / 2, 0.0), (x + w / 2, -y_leg + w / 2, Hs - ts)),
            board(f"back_post{i}", (x - w / 2, -y_leg - w / 2, Hs), (x + w / 2, -y_leg + w / 2, top)),
            # stretcher 60 % of the leg thick and 30 mm high, ending on the legs' faces
            board(f"stretcher{i}", (x - 0.3 * w, -y_leg + w / 2, p["stretcher_z_m"] - 0.015),
                  (x + 0.3 * w, y_leg - w / 2, p["stretcher_z_m"] + 0.015)),
        ]
    return parts, {"x_in": x_leg - w / 2, "y_post": -y_leg, "seat_top": Hs, "back_top": top}


def _back_panel(family: str, p: Mapping[str, float], frame: Mapping[str, float], bottom: float) -> Part:
    """Solid back board between the posts' inner faces, from ``bottom`` [m] up to the posts' top."""
    require(p["back_thickness_m"] < p["leg_width_m"], family, "back_thickness_m", "back thicker than the posts")
    require(bottom < frame["back_top"], family, "back_gap_m", "gap under the back reaches its top")
    b, x, y = p["back_thickness_m"], frame["x_in"], frame["y_post"]
    return board("back", (-x, y - b / 2, bottom), (x, y + b / 2, frame["back_top"]))


@register("chair", "chair", {
    **_CHAIR_BASE,
    "back_thickness_m": (0.015, 0.022),
    "back_gap_m": (0.05, 0.15),  # open gap between seat and back panel
})
def chair(p: Mapping[str, float]) -> list[Part]:
    """Dining chair: seat on four legs, a solid back panel between the back posts."""
    parts, frame = _chair_frame(p)
    return [*parts, _back_panel("chair", p, frame, frame["seat_top"] + p["back_gap_m"])]


@register("chair_slatted", "chair", {
    **_CHAIR_BASE,
    "slat_count": (3.0, 6.0),
    "slat_width_m": (0.02, 0.04),
    "slat_thickness_m": (0.015, 0.02),
    "top_rail_height_m": (0.05, 0.09),
})
def chair_slatted(p: Mapping[str, float]) -> list[Part]:
    """Chair whose back is vertical slats from the seat up to a top rail between the posts."""
    parts, frame = _chair_frame(p)
    n, sw, st, rail = count(p["slat_count"]), p["slat_width_m"], p["slat_thickness_m"], p["top_rail_height_m"]
    x_in, y, top = frame["x_in"], frame["y_post"], frame["back_top"]
    pitch = 2 * x_in / (n + 1)
    require(n >= 1, "chair_slatted", "slat_count", "a slatted back needs at least one slat")
    require(sw < pitch, "chair_slatted", "slat_width_m", f"{n} slats of {sw:.3f} m do not fit between the posts")
    require(st < p["leg_width_m"], "chair_slatted", "slat_thickness_m", "slats thicker than the posts")
    require(rail < top - frame["seat_top"], "chair_slatted", "top_rail_height_m", "top rail taller than the back")
    parts.append(board("top_rail", (-x_in, y - st / 2, top - rail), (x_in, y + st / 2, top)))
    for k in range(n):
        x = -x_in + (k + 1) * pitch
        parts.append(board(f"slat{k}", (x - sw / 2, y - st / 2, frame["seat_top"]),
                           (x + sw / 2, y + st / 2, top - rail)))
    return parts


@register("armchair", "chair", {
    **_CHAIR_BASE,
    "seat_width_m": (0.50, 0.60),  # armchairs are wider than side chairs
    "seat_depth_m": (0.45, 0.52),
    "back_thickness_m": (0.015, 0.022),
    "back_gap_m": (0.05, 0.12),
    "arm_height_m": (0.18, 0.25),  # armrest above the seat
    "arm_width_m": (0.05, 0.08),
    "arm_thickness_m": (0.02, 0.03),
    "arm_overhang_m": (0.0, 0.04),  # armrest beyond the front legs
})
def armchair(p: Mapping[str, float]) -> list[Part]:
    """Chair with a solid back and two armrests on posts above the front legs."""
    parts, frame = _chair_frame(p)
    parts.append(_back_panel("armchair", p, frame, frame["seat_top"] + p["back_gap_m"]))
    w, aw, at = p["leg_width_m"], p["arm_width_m"], p["arm_thickness_m"]
    z_arm = frame["seat_top"] + p["arm_height_m"]
    require(aw >= w, "armchair", "arm_width_m", "armrests narrower than the posts under them")
    require(z_arm + at < frame["back_top"], "armchair", "arm_height_m", "armrests above the back")
    x_leg, y_front = frame["x_in"] + w / 2, p["seat_depth_m"] / 2 - w / 2
    for i, s in enumerate((-1.0, 1.0)):
        x = s * x_leg
        parts.append(board(f"arm_post{i}", (x - w / 2, y_front - w / 2, frame["seat_top"]),
                           (x + w / 2, y_front + w / 2, z_arm)))
        # the armrest ends on the back post's front face
        parts.append(board(f"arm{i}", (x - aw / 2, frame["y_post"] + w / 2, z_arm),
                           (x + aw / 2, p["seat_depth_m"] / 2 + p["arm_overhang_m"], z_arm + at)))
    return parts


@register("bench", "bench", {
    "seat_length_m": (1.0, 1.6),  # two to three seats
    "seat_depth_m": (0.30, 0.40),
    "seat_thickness_m": (0.03, 0.045),
    "seat_height_m": (0.42, 0.48),
    "leg_width_m": (0.045, 0.07),
    "leg_inset_m": (0.03, 0.10),  # leg's outer face to the seat's end
    "stretcher_height_m": (0.05, 0.08),
    "stretcher_thickness_m": (0.02, 0.03),
    "stretcher_z_m": (0.10, 0.20),  # stretcher's lower face above the floor
    "density_kg_m3": HARDWOOD_KG_M3,
    "friction": WOOD_FRICTION,
})
def bench(p: Mapping[str, float]) -> list[Part]:
    """Backless bench: a thick seat board on four legs, long stretchers between the legs."""
    L, D, t, H = p["seat_length_m"], p["seat_depth_m"], p["seat_thickness_m"], p["seat_height_m"]
    w, sh, sth, sz = p["leg_width_m"], p["stretcher_height_m"], p["stretcher_thickness_m"], p["stretcher_z_m"]
    require(sth < w, "bench", "stretcher_thickness_m", "stretchers thicker than the legs")
    require(sz + sh < H - t, "bench", "stretcher_z_m", "stretchers above the seat")
    x_leg, y_leg = L / 2 - p["leg_inset_m"] - w / 2, D / 2 - w / 2
    parts: list[Part] = [board("seat", (-L / 2, -D / 2, H - t), (L / 2, D / 2, H))]
    for ix, sx in enumerate((-1.0, 1.0)):
        for iy, sy in enumerate((-1.0, 1.0)):
            x, y = sx * x_leg, sy * y_leg
            parts.append(board(f"leg{2 * ix + iy}", (x - w / 2, y - w / 2, 0.0), (x + w / 2, y + w / 2, H - t)))
    for i, sy in enumerate((-1.0, 1.0)):
        y = sy * y_leg
        parts.append(board(f"stretcher{i}", (-x_leg + w / 2, y - sth / 2, sz), (x_leg - w / 2, y + sth / 2, sz + sh)))
    return parts


@register("stool", "stool", {
    "seat_diameter_m": (0.32, 0.40),
    "seat_thickness_m": (0.03, 0.045),
    "seat_height_m": (0.45, 0.76),  # low stool to bar stool
    "leg_count": (3.0, 4.0),
    "leg_radius_m": (0.016, 0.022),  # turned legs 32–44 mm across
    "leg_inset_m": (0.02, 0.05),  # seat rim to the leg's top
    "leg_splay_rad": (0.0, 0.12),  # legs lean outward up to ~7°
    "rung_radius_m": (0.009, 0.013),
    "rung_z_m": (0.15, 0.30),
    "density_kg_m3": HARDWOOD_KG_M3,
    "friction": WOOD_FRICTION,
})
def stool(p: Mapping[str, float]) -> list[Part]:
    """Round seat on three or four splayed round legs joined by round rungs.

    The legs' upper ends and the rungs' ends are buried in the seat and the legs, as mortised
    joints are, so parts overlap and the mass comes from the union.
    """
    R, ts, Hs = p["seat_diameter_m"] / 2, p["seat_thickness_m"], p["seat_height_m"]
    n, r, splay, rr, zr = (count(p["leg_count"]), p["leg_radius_m"], p["leg_splay_rad"],
                           p["rung_radius_m"], p["rung_z_m"])
    require(n >= 3, "stool", "leg_count", "a stool needs at least three legs")
    require(rr < r, "stool", "rung_radius_m", "rungs thicker than the legs")
    require(zr < Hs - ts - 0.05, "stool", "rung_z_m", "rungs too close to the seat")
    rho_top = R - p["leg_inset_m"] - r
    z_top = Hs - ts + r * np.sin(splay) + 0.005  # 5 mm into the seat beyond the tilted end's rim
    z_bottom = r * np.sin(splay)  # the tilted end's lowest rim point touches the floor
    rho_bottom = rho_top + (z_top - z_bottom) * np.tan(splay)
    parts: list[Part] = [CylinderPart("seat", np.array([0.0, 0.0, Hs - ts / 2]), R, ts / 2)]
    axis_points = []
    for k in range(n):
        u = np.array([np.cos(2 * np.pi * k / n), np.sin(2 * np.pi * k / n), 0.0])
        top, bottom = rho_top * u + [0.0, 0.0, z_top], rho_bottom * u + [0.0, 0.0, z_bottom]
        parts.append(CylinderPart.between(f"leg{k}", bottom, top, r))
        s = (zr - z_bottom) / (z_top - z_bottom)
        axis_points.append(bottom + s * (top - bottom))
    for k in range(n):  # each rung runs from one leg's axis to the next
        parts.append(CylinderPart.between(f"rung{k}", axis_points[k], axis_points[(k + 1) % n], rr))
    return parts
