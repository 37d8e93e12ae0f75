"""Certificates of critical-point listings: the stand-alone checker accepts the true ones and
rejects planted falsehoods and mutants."""

import copy
import json
import subprocess
import sys
import tomllib
from fractions import Fraction
from pathlib import Path

import pytest

from apfcheck import checker
from apfcheck.certificates import critical_points_certificate
from apfcheck.certificates.mutate import KINDS, trial
from apfcheck.equilibria import find_critical_points, resolve_goal
from apfcheck.scenario import load_scenario

CHECKER = Path(checker.__file__)


@pytest.fixture(scope="module")
def paper_dock():
    s = load_scenario("paper")
    report = find_critical_points(s, resolve_goal(s, "dock"), revalidate=False)
    cert = critical_points_certificate(s, "dock", report)
    assert cert.written, cert.reason
    return report, cert


def test_a_bare_interpreter_accepts_the_paper_dock_certificate(paper_dock, tmp_path):
    report, cert = paper_dock
    doc, toml = tmp_path / "c.json", tmp_path / "c.scenario.toml"
    doc.write_text(json.dumps(cert.document), encoding="utf-8")
    toml.write_text(cert.scenario_toml, encoding="utf-8")
    # -I -S: no site-packages, no user paths; the checker must stand on the stdlib alone.
    proc = subprocess.run([sys.executable, "-I", "-S", str(CHECKER), str(doc), str(toml)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    kinds = sorted(cp.type for cp in report.critical_points)
    assert proc.stdout.startswith(f"valid: {len(kinds)} critical points")
    # The checker finds, by its own arithmetic, the points the engine certified.
    assert sorted(p["type"] for p in cert.document["points"]) == kinds
    for p, cp in zip(cert.document["points"], _by_box(report, cert), strict=True):
        (x0, x1), (y0, y1) = ((float(Fraction(a)), float(Fraction(b)))
                              for a, b in p["box"])
        assert x0 < cp.point[0] < x1 and y0 < cp.point[1] < y1


def _by_box(report, cert):
    out = []
    for p in cert.document["points"]:
        (x0, x1), (y0, y1) = ((float(Fraction(a)), float(Fraction(b)))
                              for a, b in p["box"])
        out.append(next(cp for cp in report.critical_points
                        if x0 < cp.point[0] < x1 and y0 < cp.point[1] < y1))
    return out


def test_a_false_certificate_hiding_a_true_saddle_is_rejected(paper_dock):
    _, cert = paper_dock
    forged = copy.deepcopy(cert.document)
    saddle = next(k for k, p in enumerate(forged["points"]) if p["type"] == "saddle")
    leaf = next(n for n in _nodes(forged["tree"]) if n.get("point") == saddle)
    # Claim the saddle's box holds no critical point, and drop it from the listing.
    leaf.pop("point")
    leaf["leaf"] = "excluded"
    del forged["points"][saddle]
    for n in _nodes(forged["tree"]):
        if n.get("leaf") == "krawczyk" and n["point"] > saddle:
            n["point"] -= 1
    with pytest.raises(checker.Invalid, match=r"the gradient enclosure .* contains 0"):
        checker.check(forged, cert.scenario_toml.encode())


def _nodes(tree):
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        if "leaf" not in node:
            stack += [node["lo"], node["hi"]]


def test_a_thousand_mutants_are_all_rejected(paper_dock):
    _, cert = paper_dock
    doc = copy.deepcopy(cert.document)
    scenario = cert.scenario_toml.encode()
    result = trial(doc, scenario, mutants=1000, seed=20261222)
    assert result.accepted == () and result.rejected == 1000
    assert set(result.by_kind) == set(KINDS) and min(result.by_kind.values()) > 80
    # Undone, the certificate is whole again: the mutants were the only falsehoods.
    assert checker.check(doc, scenario).startswith("valid:")


def test_the_checker_cli_says_valid_or_names_the_failing_leaf(paper_dock, tmp_path):
    _, cert = paper_dock
    toml = tmp_path / "s.toml"
    toml.write_text(cert.scenario_toml, encoding="utf-8")
    bad = copy.deepcopy(cert.document)
    bad["points"][0]["type"] = "maximum"
    (tmp_path / "bad.json").write_text(json.dumps(bad), encoding="utf-8")
    proc = subprocess.run([sys.executable, "-I", "-S", str(CHECKER), str(tmp_path / "bad.json"),
                           str(toml)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 1
    assert proc.stdout.startswith("invalid: the krawczyk leaf at depth ")
    assert "is listed as 'maximum'; the interval Hessian says" in proc.stdout
    missing = subprocess.run([sys.executable, "-I", "-S", str(CHECKER), "nope.json", str(toml)],
                             capture_output=True, text=True, timeout=60)
    assert missing.returncode == 2 and missing.stderr.startswith("cannot read:")


@pytest.fixture(scope="module")
def ring_certificate():
    s = load_scenario("paper-code")
    report = find_critical_points(s, resolve_goal(s, "fire:1"), revalidate=False)
    (ring,) = [cp.ring for cp in report.critical_points if cp.ring is not None]
    cert = critical_points_certificate(s, "fire:1", report)
    assert cert.written, cert.reason
    return ring, cert


def test_a_ring_of_minima_is_certified_around_its_engine_radius(ring_certificate):
    ring, cert = ring_certificate
    assert checker.check(cert.document, cert.scenario_toml.encode()).startswith(
        "valid: 5 critical points (5 saddle) and a ring of minimum points")
    (entry,) = cert.document["rings"]
    lo, hi = (float(Fraction(v)) for v in entry["radius"])
    assert lo < ring.radius < hi and entry["radial_type"] == ring.radial_type == "minimum"


def test_a_ring_interval_that_misses_the_root_or_mistypes_it_is_rejected(ring_certificate):
    _, cert = ring_certificate
    scenario = cert.scenario_toml.encode()
    moved = copy.deepcopy(cert.document)
    lo, hi = (Fraction(v) for v in moved["rings"][0]["radius"])
    moved["rings"][0]["radius"] = [str(hi + (hi - lo)), str(hi + 2 * (hi - lo))]
    with pytest.raises(checker.Invalid, match="ring: the Krawczyk image"):
        checker.check(moved, scenario)
    typed = copy.deepcopy(cert.document)
    typed["rings"][0]["radial_type"] = "maximum"
    with pytest.raises(checker.Invalid, match="listed as 'maximum'"):
        checker.check(typed, scenario)


def test_a_ring_leaf_where_U_is_not_radial_is_rejected(ring_certificate):
    # A box by a tree: that tree's term reaches it, so the ring's argument does not hold.
    _, cert = ring_certificate
    doc = tomllib.loads(cert.scenario_toml, parse_float=Fraction)
    u = checker.Potential(doc, checker.goal_point(doc, "fire:1"))
    (cx, cy), rho0, _ = u.repellers[0]
    box = [(cx + rho0 / 2, cx + rho0 / 2 + Fraction(1, 100)), (cy, cy + Fraction(1, 100))]
    with pytest.raises(checker.Invalid, match="repeller 0 reaches the box"):
        checker.check_ring_leaf(u, box, cert.document["rings"][0])


def test_an_incomplete_listing_gets_no_certificate_and_the_reason_says_so():
    s = load_scenario("paper")
    report = find_critical_points(s, resolve_goal(s, "dock"), revalidate=False, max_boxes=50)
    assert not report.complete
    cert = critical_points_certificate(s, "dock", report)
    assert not cert.written and cert.reason == "the listing is not complete: nothing to certify"


def test_on_every_ring_leaf_apfcheck_s_field_vanishes_only_on_the_circle(ring_certificate):
    # Off the circle the gradient points away from it (a ring of minima): radially outward
    # beyond r*, inward inside, by apfcheck's own compiled field, at points of each ring leaf.
    import numpy as np

    from apfcheck.potential import PotentialModel

    ring, cert = ring_certificate
    s = load_scenario("paper-code")
    field = PotentialModel.from_scenario(s).numpy
    goal = resolve_goal(s, "fire:1")
    rng = np.random.default_rng(3)
    leaves = [n for n in _nodes(cert.document["tree"]) if n.get("leaf") == "ring"]
    assert leaves
    c = np.asarray(ring.center)
    for leaf in leaves:
        (x0, x1), (y0, y1) = ((float(Fraction(a)), float(Fraction(b))) for a, b in leaf["box"])
        pts = np.column_stack([rng.uniform(x0, x1, 300), rng.uniform(y0, y1, 300)])
        r = np.hypot(*(pts - c).T)
        pts, r = pts[np.abs(r - ring.radius) > 1e-7], r[np.abs(r - ring.radius) > 1e-7]
        radial = np.einsum("ij,ij->i", field.gradient(pts, goal), (pts - c) / r[:, None])
        assert (np.sign(radial) == np.sign(r - ring.radius)).all()
