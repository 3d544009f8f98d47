"""Model-free selectors that choose N of the K numbered candidates.

``geometric`` scores every label set by the three criteria the paper's prompt gives the VLM:
(1) the centre of mass lies inside the grasp points' hull and the grasps are spread apart,
(2) the finger line is parallel to gravity, (3) each grasp is locally stable (away from the
rim's corners). ``random`` is the floor any selector must beat; ``optimal`` enumerates every label
set for the lowest f_max, the ceiling on that metric.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import numpy as np

from collabot.errors import StageFailure
from collabot.grasping.grasp import Candidate, Selection
from collabot.grasping.metrics import CarryLoad, evaluate_grasps
from collabot.grasping.options import CarryOptions

PlacementTiers = Callable[[np.ndarray], np.ndarray]  # (M, N) candidate labels -> (M,) 0 best, 2 worst
Selector = Callable[[Sequence[Candidate], int, np.ndarray, np.random.Generator, float, int, PlacementTiers,
                     CarryOptions | None], Selection]
SELECTORS: dict[str, Selector] = {}

STABLE_MARGIN = 0.15  # [m] edge margin beyond which a rim grasp counts as fully stable
COM_WEIGHT = 10.0  # score lost per metre the centre of mass lies outside the grasp hull
ALTERNATIVES = 2  # next-best label sets a selection carries for the planner to fall back on, by default
# the farthest [m] a set's grasps may leave the centre of mass outside their hull: beyond
# it the pads, which have no torsional friction, let the object turn about the grasp line. On the
# generalisation benchmark's tables carried past a box, sets deep in the ranking planned and the
# tables tipped a leg onto the floor (episode 0: its fifth set, 0.27 m off); on Align episodes 1,
# 4 and 8 of Table III the first ten sets lie within 0.09 m
COM_REACH_M = 0.10
# the centre of mass within this [m] of its grasps' hull makes a set balanced; among the sets whose
# bases can be parked, balanced ones rank before the rest whatever their placement tier: two
# robots' grasp line passing a few centimetres from the centre of mass lets the object roll about
# it as it is carried (on the generalisation benchmark a table 9.9 cm off its line, chosen for a
# better-placed goal over a set 0.1 cm off, tipped a leg onto the floor)
BALANCED_M = 0.03


def register(name: str) -> Callable[[Selector], Selector]:
    """Add a selector to ``SELECTORS`` under ``name``; duplicate names are an error."""

    def decorate(fn: Selector) -> Selector:
        if name in SELECTORS:
            raise ValueError(f"selector {name!r} is already registered")
        SELECTORS[name] = fn
        return fn

    return decorate


def select_grasps(
    name: str, candidates: Sequence[Candidate], num_robots: int, com_o: np.ndarray, rng: np.random.Generator,
    friction: float = 0.5, alternatives: int = ALTERNATIVES, tiers: PlacementTiers | None = None,
    carry: CarryOptions | None = None,
) -> Selection:
    """Run the selector ``name``.

    Args:
        name: a key of ``SELECTORS``.
        candidates: the K numbered candidates.
        num_robots: N.
        com_o: (3,) centre of mass in the object frame [m].
        rng: random generator (only stochastic selectors use it).
        friction: contact μ (only selectors that solve for contact forces use it).
        alternatives: how many next-best label sets the selection carries for the planner.
        tiers: how well each label set's bases can be parked (``collabot.planning.placement``);
            the ranking selectors rank by tier first. None: all alike.
        carry: the carry's acceleration bounds the optimal selector's f_max holds (None: gravity).

    Raises:
        StageFailure: ``local_grasp`` when fewer than N candidates exist.
    """
    if name not in SELECTORS:
        raise KeyError(f"selector {name!r} not found; available: {', '.join(sorted(SELECTORS))}")
    if len(candidates) < num_robots:
        raise StageFailure("local_grasp", f"{len(candidates)} collision-free candidates for {num_robots} robots")
    return SELECTORS[name](candidates, num_robots, com_o, rng, friction, alternatives, tiers or _all_alike, carry)


def hull_distance(point: np.ndarray, vertices: np.ndarray) -> float:
    """Distance [m] from a 2-D point to the convex hull of (M, 2) vertices (0 inside)."""
    if len(vertices) == 1:
        return float(np.linalg.norm(point - vertices[0]))
    order = _hull_order(vertices)
    ring = vertices[order]
    if len(ring) >= 3:
        edges = np.roll(ring, -1, axis=0) - ring
        cross = edges[:, 0] * (point[1] - ring[:, 1]) - edges[:, 1] * (point[0] - ring[:, 0])
        if np.all(cross >= -1e-12):
            return 0.0
    return min(_segment_distance(point, a, b) for a, b in zip(ring, np.roll(ring, -1, axis=0), strict=True))


def _hull_order(vertices: np.ndarray) -> list[int]:
    """Indices of the 2-D convex hull, counter-clockwise (monotone chain; tolerates collinear sets)."""
    idx = sorted(range(len(vertices)), key=lambda i: (vertices[i, 0], vertices[i, 1]))

    def cross(o: int, a: int, b: int) -> float:
        u, v = vertices[a] - vertices[o], vertices[b] - vertices[o]
        return float(u[0] * v[1] - u[1] * v[0])

    lower: list[int] = []
    upper: list[int] = []
    for i in idx:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], i) <= 0:
            lower.pop()
        lower.append(i)
    for i in reversed(idx):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], i) <= 0:
            upper.pop()
        upper.append(i)
    return lower[:-1] + upper[:-1]


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = 0.0 if not np.any(ab) else float(np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


def geometric_score(chosen: Sequence[Candidate], com_o: np.ndarray) -> float:
    """Score of one label set: spread + gravity alignment + local stability − CoM-outside penalty."""
    centers = np.array([c.grasp.T_o_g[:3, 3] for c in chosen])
    spread = min(np.linalg.norm(a - b) for a, b in itertools.combinations(centers, 2)) if len(chosen) > 1 else 0.0
    gravity = float(np.mean([abs(c.grasp.closing[2]) for c in chosen]))
    stability = float(np.mean([min(c.edge_margin, STABLE_MARGIN) / STABLE_MARGIN for c in chosen]))
    outside = hull_distance(com_o[:2], centers[:, :2])
    return float(spread + gravity + stability - COM_WEIGHT * outside)


def geometric_scores(candidates: Sequence[Candidate], combos: np.ndarray, outside: np.ndarray) -> np.ndarray:
    """``geometric_score`` of every row of (M, N) ``combos`` (indices into ``candidates``) at once,
    given each row's ``hull_distances`` (``outside``): with six robots and 30 candidates that is
    593,775 sets, minutes one by one with ``geometric_score``, the reference a test compares this
    with (``benchmarks/selection_scaling.py`` prints both)."""
    centers = np.array([c.grasp.T_o_g[:3, 3] for c in candidates])
    gravity = np.array([abs(c.grasp.closing[2]) for c in candidates])[combos].mean(axis=1)
    stability = (np.minimum([c.edge_margin for c in candidates], STABLE_MARGIN) / STABLE_MARGIN)[combos].mean(axis=1)
    pairs = list(itertools.combinations(range(combos.shape[1]), 2))
    if pairs:
        gaps = np.linalg.norm(centers[:, None] - centers[None], axis=-1)
        spread = np.min([gaps[combos[:, a], combos[:, b]] for a, b in pairs], axis=0)
    else:
        spread = np.zeros(len(combos))
    return spread + gravity + stability - COM_WEIGHT * outside


def hull_distances(point: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """(M,) ``hull_distance`` from a 2-D point to each of (M, N, 2) vertex sets' convex hulls.

    The point is outside a hull exactly when the vertices' bearings from it leave a gap wider
    than π; then its distance is the nearest of the segments between any two vertices (a hull
    edge is one of them and every other lies inside the hull)."""
    offsets = vertices - point
    if vertices.shape[1] == 1:
        return np.linalg.norm(offsets[:, 0], axis=1)
    bearings = np.sort(np.arctan2(offsets[..., 1], offsets[..., 0]), axis=1)
    gaps = np.concatenate([np.diff(bearings, axis=1), (2 * np.pi - (bearings[:, -1] - bearings[:, 0]))[:, None]],
                          axis=1)
    outside = gaps.max(axis=1) > np.pi
    nearest = np.full(len(vertices), np.inf)
    for a, b in itertools.combinations(range(vertices.shape[1]), 2):
        start, edge = vertices[:, a], vertices[:, b] - vertices[:, a]
        length2 = np.einsum("ij,ij->i", edge, edge)
        t = np.clip(np.einsum("ij,ij->i", point - start, edge) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
        nearest = np.minimum(nearest, np.linalg.norm(point - (start + t[:, None] * edge), axis=1))
    return np.where(outside, nearest, 0.0)


@register("geometric")
def select_geometric(
    candidates: Sequence[Candidate], num_robots: int, com_o: np.ndarray, rng: np.random.Generator, friction: float,
    alternatives: int, tiers: PlacementTiers, carry: CarryOptions | None,
) -> Selection:
    """Exhaustive search over label sets for the best ``geometric_score`` (ties: lowest labels),
    ranked: the centre of mass within ``COM_REACH_M`` of the grasps' hull first, then the bases
    parkable (placement tier 0 or 1), then the centre within ``BALANCED_M``, then the tier; the
    next-best sets only among those within ``COM_REACH_M``."""
    combos = np.fromiter(itertools.chain.from_iterable(itertools.combinations(range(len(candidates)), num_robots)),
                         dtype=np.intp).reshape(-1, num_robots)
    centers = np.array([c.grasp.T_o_g[:2, 3] for c in candidates])
    outside = hull_distances(com_o[:2], centers[combos])
    scores = geometric_scores(candidates, combos, outside)
    labels = np.array([c.label for c in candidates])[combos]
    # a set that leaves the centre of mass beyond COM_REACH_M of its hull ranks last whatever its
    # tier; among the rest, the sets whose bases cannot be parked (tier 2) rank after those that
    # can, and within those the balanced sets first: a tier-1 set only costs IK a shifted base, an
    # unbalanced set tips the object once it is lifted
    tier = tiers(labels)
    order = np.lexsort((-scores, tier, outside > BALANCED_M, tier == 2, outside > COM_REACH_M))  # stable
    rest = order[1:][outside[order[1:]] <= COM_REACH_M]
    best = tuple(int(k) for k in labels[order[0]])
    pool = fallback_pool(best, labels[rest], alternatives)
    return Selection(best, "geometric", f"labels {list(best)}", "ok", float(scores[order[0]]),
                     tuple(tuple(int(k) for k in row) for row in pool))


def fallback_pool(best: tuple[int, ...], ranked: np.ndarray, alternatives: int) -> np.ndarray:
    """The first ``alternatives`` rows of the (M, N) ``ranked`` next-best label sets and (when the
    ranking holds more) for each grasp and each pair of grasps of the ``best`` set, the best set
    without it; in ranking order.

    The planner skips every set that holds all the grasps a failure blamed: one robot's grasp, or
    two whose bases met in IK. The top of a ranking varies one grasp at a time, so with six robots
    every one of its first 30 sets held the pair two bases met on; these sets are where the planner
    goes next.
    """
    chosen = set(range(min(alternatives, len(ranked))))
    holds = {label: (ranked == label).any(axis=1) for label in best}
    for size in (1, 2):
        for blamed in itertools.combinations(best, size):
            holding = np.logical_and.reduce([holds[label] for label in blamed])
            if any(not holding[i] for i in chosen) or holding.all():
                continue  # a set without it is in the pool already, or there is none
            chosen.add(int(np.argmin(holding)))
    return ranked[sorted(chosen)]


@register("random")
def select_random(
    candidates: Sequence[Candidate], num_robots: int, com_o: np.ndarray, rng: np.random.Generator, friction: float,
    alternatives: int, tiers: PlacementTiers, carry: CarryOptions | None,
) -> Selection:
    """N distinct labels uniformly at random (a baseline: it ignores ``tiers``)."""
    picks = rng.choice(len(candidates), size=num_robots, replace=False)
    chosen = [candidates[int(i)] for i in sorted(picks)]
    labels = tuple(c.label for c in chosen)
    others = [s for s in itertools.combinations(candidates, num_robots) if tuple(c.label for c in s) != labels]
    order = rng.permutation(len(others))[:alternatives]
    return Selection(labels, "random", f"labels {list(labels)}", "ok", geometric_score(chosen, com_o),
                     _labels([others[int(i)] for i in order]))


@register("optimal")
def select_optimal(
    candidates: Sequence[Candidate], num_robots: int, com_o: np.ndarray, rng: np.random.Generator, friction: float,
    alternatives: int, tiers: PlacementTiers, carry: CarryOptions | None,
) -> Selection:
    """Every N-subset of the K candidates, the one with the lowest f_max (paper Eq. 6) under gravity −z.

    An upper-bound reference on f_max that no selector can beat on the same candidates (the score
    is −f_max per unit weight), so it ignores ``tiers``. K = 15, N = 3 is 455 solves of the parametrised
    force problem.

    Raises:
        StageFailure: ``local_grasp`` when no N-subset can hold the object.
    """
    feasible = []
    load = candidates_carry_load(candidates, com_o, carry)
    for subset in itertools.combinations(candidates, num_robots):
        f_max = evaluate_grasps([c.grasp for c in subset], com_o, 1.0, friction, carry=load).f_max
        if np.isfinite(f_max):
            feasible.append((f_max, subset))
    if not feasible:
        raise StageFailure("local_grasp", f"no {num_robots} of the {len(candidates)} candidates can hold the object")
    feasible.sort(key=lambda item: item[0])  # stable: ties keep enumeration order
    best_f, best = feasible[0]
    labels = tuple(c.label for c in best)
    return Selection(labels, "optimal", f"labels {list(labels)}", "ok", -float(best_f),
                     _labels([subset for _, subset in feasible[1:1 + alternatives]]))


def candidates_carry_load(candidates: Sequence[Candidate], com_o: np.ndarray,
                          carry: CarryOptions | None) -> CarryLoad | None:
    """The carry load of ``carry``'s bounds on an object known only by its candidates: its radius of
    gyration taken as the contacts' RMS horizontal distance from the centre of mass (as if the
    mass lay on the rim the candidates line: an upper bound for furniture, whose mass is inside)."""
    if carry is None:
        return None
    points = np.concatenate([c.grasp.contacts for c in candidates])
    radius = float(np.sqrt(np.mean(np.sum((points[:, :2] - com_o[:2]) ** 2, axis=1))))
    return CarryLoad.bounded(carry.acceleration_mps2, carry.angular_acceleration_radps2, radius)


def _all_alike(sets: np.ndarray) -> np.ndarray:
    return np.zeros(len(sets), dtype=int)


def _labels(sets: Sequence[Sequence[Candidate]]) -> tuple[tuple[int, ...], ...]:
    return tuple(tuple(c.label for c in subset) for subset in sets)
