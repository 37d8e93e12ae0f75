"""The certified domain: the arena, joined with a square around a ring that crosses its edge.

A repelling goal near the arena's edge has a ring of critical points that the edge cuts; on the
arena alone grad U vanishes on the boundary and the winding cannot be certified. The union's
cells and outline winding are checked on a potential whose answer is known (one goal, no
repellers: grad U = q - g winds once around any curve enclosing g, never around one that
does not).
"""

from __future__ import annotations

import math

import pytest

from apfcheck.equilibria import find_critical_points
from apfcheck.equilibria.certify import interval_model
from apfcheck.equilibria.index import domain_cells, domain_winding, outer_winding
from apfcheck.scenario import load_scenario, parse
from apfcheck.settings import get_profile

ARENA = (-1.0, 1.0, -1.0, 1.0)
OPEN = parse({"name": "open", "robots": {"count": 1, "battery": [80]},
              "potential": {"robots_repel": False}})


def _area(cells) -> float:
    return sum((x1 - x0) * (y1 - y0) for (x0, x1), (y0, y1) in cells)


@pytest.mark.parametrize("square", [
    (0.6, 1.3, -0.3, 0.3),    # sticks out of one side
    (0.6, 1.3, 0.6, 1.3),     # covers a corner
    (-0.2, 0.2, -1.4, 1.4),   # sticks out of two opposite sides
])
def test_cells_are_disjoint_and_cover_the_union(square):
    cells = domain_cells([ARENA, square])
    assert cells[0] == ((-1.0, 1.0), (-1.0, 1.0))
    inter = (max(0.0, min(ARENA[1], square[1]) - max(ARENA[0], square[0]))
             * max(0.0, min(ARENA[3], square[3]) - max(ARENA[2], square[2])))
    union = 4.0 + (square[1] - square[0]) * (square[3] - square[2]) - inter
    assert math.isclose(_area(cells), union)
    for (x0, x1), (y0, y1) in cells[1:]:  # the extra cells lie outside the arena
        mx, my = (x0 + x1) / 2, (y0 + y1) / 2
        assert not (-1 < mx < 1 and -1 < my < 1)


@pytest.mark.parametrize(("goal", "square", "winding"), [
    ((1.2, 0.0), (0.9, 1.5, -0.1, 0.1), 1),   # the goal lies only in the square
    ((1.2, 1.2), (0.9, 1.5, 0.9, 1.5), 1),    # ... past a corner
    ((0.0, 1.3), (-0.2, 0.2, -1.4, 1.4), 1),  # ... in one arm of a cross
    ((1.8, 0.0), (0.9, 1.5, -0.1, 0.1), 0),   # outside the union
    ((0.0, 0.0), (0.9, 1.5, -0.1, 0.1), 1),   # in the arena
])
def test_outline_winding_counts_the_zeros_of_the_union(goal, square, winding):
    im = interval_model(OPEN)
    assert domain_winding(im, goal, [ARENA, square]) == winding
    assert outer_winding(im, goal, ARENA) == (1 if max(map(abs, goal)) < 1 else 0)


def test_outline_winding_of_the_arena_alone_is_outer_winding():
    im = interval_model(load_scenario("paper"))
    assert domain_winding(im, (0.9, -0.9), [ARENA]) == outer_winding(im, (0.9, -0.9), ARENA)


@pytest.mark.parametrize("fire", [(0.9, 0.0), (0.9, 0.9), (-0.85, 0.1)])
def test_a_ring_cut_by_the_edge_is_certified_whole_on_the_enlarged_domain(fire):
    s = parse({"name": "edge", "robots": {"count": 1, "battery": [80]},
               "potential": {"fires_repel": True, "robots_repel": False},
               "fires": [{"center": list(fire)}]})
    rep = find_critical_points(s, fire, settings=get_profile("quick"), revalidate=False)
    assert rep.complete and rep.index_sum == rep.boundary_winding == 0
    (ring,) = [cp.ring for cp in rep.critical_points]
    assert rep.domain[0] == ARENA and len(rep.domain) == 2
    x0, x1, y0, y1 = rep.domain[1]
    cx, cy = ring.center
    assert x0 < cx - ring.radius and cx + ring.radius < x1
    assert y0 < cy - ring.radius and cy + ring.radius < y1
    assert any("cross the arena's edge" in n for n in rep.notes)
    assert rep.to_json_dict()["domain"] == [list(ARENA), [x0, x1, y0, y1]]


def test_a_ring_inside_the_arena_keeps_the_arena_as_the_domain():
    rep = find_critical_points(load_scenario("paper-code"), (0.5, 0.5),
                               settings=get_profile("quick"), revalidate=False)
    assert rep.complete and rep.domain == (ARENA,)
    assert not any("arena's edge" in n for n in rep.notes)
