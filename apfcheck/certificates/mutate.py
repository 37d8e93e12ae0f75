"""Mutants of a certificate, for showing that the checker rejects every falsehood.

Each mutation makes the certificate false whatever the potential: it drops a subtree, moves
a leaf's or a point's box edge by one ulp, flips a point's type, claims a Krawczyk, pole or
ring box excluded, swaps a split's axis, points a Krawczyk leaf at another point, or names
another scenario file. Mutations are made in place and undone, so a trial of thousands costs
one copy.
"""

from __future__ import annotations

import math
import random
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from apfcheck import checker

__all__ = ["KINDS", "MutationTrial", "mutate", "trial"]

#: The mutations, by name.
KINDS = ("drop", "edge", "type", "witness", "reason", "axis", "index", "hash")


@dataclass(frozen=True)
class MutationTrial:
    """The outcome of :func:`trial`.

    Parameters
    ----------
    mutants, rejected
        Mutants made, and how many of them the checker rejected.
    by_kind
        Mutants made, by mutation (:data:`KINDS`).
    accepted
        The kind of every mutant the checker accepted (empty when all were rejected).
    """

    mutants: int
    rejected: int
    by_kind: dict[str, int]
    accepted: tuple[str, ...]


def _nodes(tree: dict) -> list[dict]:
    out, stack = [], [tree]
    while stack:
        node = stack.pop()
        out.append(node)
        if "leaf" not in node:
            stack += [node["lo"], node["hi"]]
    return out


def _ulp(text: str, rng: random.Random) -> str:
    # A neighbouring double, as an exact fraction: no longer the box the splits give.
    value = math.nextafter(float(Fraction(text)), rng.choice((math.inf, -math.inf)))
    return str(Fraction(value))


def _change(kind: str, old: Any, doc: dict, rng: random.Random) -> Any:
    if kind == "drop":
        return None
    if kind in ("edge", "witness"):
        return _ulp(old, rng)
    if kind == "type":
        return "maximum" if old != "maximum" else "minimum"
    if kind == "reason":
        return "excluded"
    if kind == "axis":
        return 1 - old
    if kind == "index":
        return (old + 1) % len(doc["points"])
    return ("0" if old[0] != "0" else "1") + old[1:]


def mutate(doc: dict, rng: random.Random, nodes: list[dict] | None = None
           ) -> tuple[str, Callable[[], None]]:
    """Make one mutation of ``doc`` in place; ``(kind, undo)``.

    Examples
    --------
    >>> doc = {"scenario": {"sha256": "ab"}, "points": [], "tree": {"leaf": "excluded",
    ...        "box": [["0", "1"], ["0", "1"]]}}
    >>> kind, undo = mutate(doc, random.Random(1))
    >>> kind in ("edge", "hash")  # the only places this one-leaf tree offers
    True
    >>> undo(); doc["tree"]["box"], doc["scenario"]["sha256"]
    ([['0', '1'], ['0', '1']], 'ab')
    """
    nodes = _nodes(doc["tree"]) if nodes is None else nodes
    leaves = [n for n in nodes if "leaf" in n]
    places = {
        "drop": [(n, side) for n in nodes if "leaf" not in n for side in ("lo", "hi")],
        "edge": [(n["box"][i], j) for n in leaves for i in range(2) for j in range(2)],
        "type": [(p, "type") for p in doc["points"]],
        "witness": [(p["box"][i], j) for p in doc["points"] for i in range(2) for j in range(2)],
        "reason": [(n, "leaf") for n in leaves if n["leaf"] in ("krawczyk", "pole", "ring")],
        "axis": [(n, "split") for n in nodes if "leaf" not in n],
        "index": [(n, "point") for n in leaves if n["leaf"] == "krawczyk"]
        if len(doc["points"]) > 1 else [],
        "hash": [(doc["scenario"], "sha256")],
    }
    kind = rng.choice([k for k in KINDS if places[k]])
    where, key = rng.choice(places[kind])
    old = where[key]
    where[key] = _change(kind, old, doc, rng)

    def undo() -> None:
        where[key] = old

    return kind, undo


def trial(doc: dict, scenario: bytes, *, mutants: int = 1000, seed: int = 0) -> MutationTrial:
    """Check ``mutants`` mutants of ``doc`` (a valid certificate) against ``scenario``."""
    rng = random.Random(seed)
    nodes = _nodes(doc["tree"])
    kinds: Counter[str] = Counter()
    accepted = []
    for _ in range(mutants):
        kind, undo = mutate(doc, rng, nodes)
        kinds[kind] += 1
        try:
            checker.check(doc, scenario)
            accepted.append(kind)
        except (checker.Invalid, KeyError, TypeError, ValueError, ZeroDivisionError):
            pass
        finally:
            undo()
    return MutationTrial(mutants, mutants - len(accepted), dict(sorted(kinds.items())),
                         tuple(accepted))
