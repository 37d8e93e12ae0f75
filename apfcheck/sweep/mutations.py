"""Seeded mutations of sweep folders, sweep cache entries and paving files.

These are the inputs the sweep readers must survive: ``apfcheck where`` and ``verify --where``
(a sweep folder or a paving), and ``sweep --resume`` (a cache entry). Each class is a function
of a :class:`random.Random`, so a (seed, index) pair always gives the same files. The classes
follow the adversarial run of issue 19: statuses outside the verdict set, markup in every
string field (values and keys), NaN, infinities and huge integers where numbers go, wrong
types, truncations, tables named outside the folder or reached by a symlink out of it, FIFOs
and devices, deep nesting, and edited, re-sealed or foreign cache entries.

:func:`exercise` reads one mutation the way apfcheck does and says what happened; it is what
``benchmarks/fuzz_scenarios.py`` and ``tests/properties/test_where_markup.py`` count.

Examples
--------
>>> import random, tempfile
>>> m = mutate(random.Random(1), "paving_status")
>>> with tempfile.TemporaryDirectory() as d:
...     exercise(m, materialize(m, Path(d)))
'rejected'
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import os
import random
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

__all__ = ["KINDS", "MARKUP", "MARK_ATTR", "MARK_TAG", "SweepMutation", "base_paving",
           "base_sweep", "exercise", "find_injection", "materialize", "mutate",
           "string_paths"]

#: An element and an attribute no apfcheck output ever writes: if an HTML parser finds either
#: in a rendered page, text from a file got through unescaped.
MARK_TAG = "apfinj"
MARK_ATTR = "apfinj-attr"
#: Markup that tries every way out of a text node or an attribute value.
MARKUP = (
    f'"><{MARK_TAG} {MARK_ATTR}="1">',
    f"' {MARK_ATTR}='2' x='",
    f'" {MARK_ATTR}="3" x="',
    f"</title></text></svg><{MARK_TAG}>",
    f"<script>{MARK_TAG}()</script>",
    f"<img src=x {MARK_ATTR}=4>",
    "<!--", "-->", "<![CDATA[", "]]>", "&amp;", "&#34;&#39;", "&quot;",
    "\x1b[31m", "\u202e", "\x00", "\n# heading", "[x](javascript:alert(1))",
)
_HOSTILE_STATUS = [*(m + "PROVED" for m in MARKUP[:6]), "proved", "PROVED ", "", "OK",
                   'ERROR" onmouseover="alert(1)', 1, 0.5, True, ["PROVED"], {"s": "PROVED"}]
_HOSTILE_PAVING_STATUS = [*(m + "proved" for m in MARKUP[:6]), "PROVED", "proved ", "", 1,
                          None, ["proved"], 'undecided" onmouseover="alert(1)']
#: JSON texts put where a number goes.
_HOSTILE_NUMBERS = ["NaN", "Infinity", "-Infinity", "1e999", "-1e400", "9" * 40, "-" + "9" * 400,
                    '"0.1"', "true", "null", "[]", "{}", "1e-400", "1.7976931348623157e308"]


class _Collector(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.found: list[str] = []
        self._in: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == MARK_TAG:
            self.found.append(f"<{tag}>")
        for name, _ in attrs:
            if name == MARK_ATTR or name.startswith("on"):
                self.found.append(f"<{tag} {name}=...>")
        self._in.append(tag)

    def handle_endtag(self, tag: str) -> None:
        if self._in and self._in[-1] == tag:
            self._in.pop()

    def handle_data(self, data: str) -> None:
        if self._in and self._in[-1] in ("script", "style") and MARK_TAG in data:
            self.found.append(f"<{self._in[-1]}> holding {MARK_TAG}")


def find_injection(text: str) -> list[str]:
    """What an HTML parser sees in ``text`` that came from :data:`MARKUP` unescaped.

    Examples
    --------
    >>> find_injection('<p class="x">&lt;apfinj&gt;</p>')
    []
    >>> find_injection('<circle class="point "><apfinj apfinj-attr="1">"/>')
    ['<apfinj>', '<apfinj apfinj-attr=...>']
    """
    parser = _Collector()
    parser.feed(text)
    parser.close()
    return parser.found


# -- the documents mutated ---------------------------------------------------------------


def base_sweep() -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """A sweep's ``sweep.json`` and rows as ``apfcheck sweep`` writes them (2 x 2 points and
    one invalid point, a claim and the equilibria measure)."""
    from apfcheck.sweep.params import ParamRange, Sample
    from apfcheck.sweep.run import sweep_manifest, table_row

    doc = {"potential": {"k_rep": 0.3, "rho0": 0.2},
           "assumptions": [{"id": "a", "text": "t", "readings": [
               {"name": "fast", "set": {"potential": {"k_rep": 0.5}}}]}]}
    ranges = [ParamRange("potential.k_rep", 0.1, 0.4, 2),
              ParamRange("potential.rho0", 0.15, 0.3, 2)]
    items = ("claim:thm1.convergence", "measure:equilibria")
    man = sweep_manifest(doc, ranges, items, n_points=5, sample=Sample("grid"), seed=0,
                         profile="quick", base_name="paper-code", table="sweep.parquet")
    statuses = ["PROVED", "REFUTED", "NOT_REFUTED", "INCONCLUSIVE"]
    rows = []
    for i, (k, r) in enumerate(itertools.product([0.1, 0.4], [0.15, 0.3])):
        claim = {"status": statuses[i], "robustness": "robust", "message": f"point {i}",
                 "duration_s": 0.5, "corrected_status": "PROVED", "evidence.min_h": -0.25 * i}
        bad = i % 2 == 1
        eq = {"no_false_minimum": "REFUTED" if bad else "PROVED", "false_minima": int(bad),
              "saddles": 2, "other_critical_points": 2 + bad, "complete": True,
              "goals_with_false_minimum": "fire:1" if bad else "",
              "fire:1.no_false_minimum": "REFUTED" if bad else "PROVED",
              "fire:1.false_minima": int(bad), "dock.no_false_minimum": "PROVED",
              "dock.false_minima": 0, "duration_s": 1.5}
        rows.append(table_row(i, {"potential.k_rep": k, "potential.rho0": r}, items,
                         {items[0]: claim, items[1]: eq}, "ab" * 32, None))
    rows.append(table_row(4, {"potential.k_rep": -0.1, "potential.rho0": 0.2}, items, {}, None,
                     "potential.k_rep: expected a number > 0, got -0.1"))
    return man, rows


def base_paving() -> dict[str, Any]:
    """A paving as ``apfcheck region`` writes it: proved, refuted and undecided boxes."""
    from apfcheck.sweep.region import Paving, PavingBox

    boxes = (
        PavingBox({"k_rep": (0.1, 0.25), "rho0": (0.15, 0.3)}, "proved", 1, "dock: 12 boxes"),
        PavingBox({"k_rep": (0.25, 0.4), "rho0": (0.15, 0.225)}, "refuted", 2,
                  "fire:1: certified false minimum at (0.1, 0.2)",
                  {"k_rep": 0.325, "rho0": 0.1875},
                  {"text": "fire:1: minimum", "goal": "fire:1", "point": [0.1, 0.2]}),
        PavingBox({"k_rep": (0.25, 0.4), "rho0": (0.225, 0.3)}, "undecided", 2,
                  "dock: 3 boxes left"),
    )
    return Paving("paper-code", ("fire:1", "dock"), ("k_rep", "rho0"),
                  {"k_rep": (0.1, 0.4), "rho0": (0.15, 0.3)}, 2, boxes,
                  base={"k_rep": 0.3, "rho0": 0.2},
                  stats={"boxes_examined": 7, "seconds": 1.25}).to_json_dict()


def _base_cache_record() -> tuple[str, dict[str, Any]]:
    return "claim:thm1.convergence", {
        "status": "REFUTED", "robustness": "robust", "message": "a false minimum at (0.1, 0.2)",
        "duration_s": 2.5, "corrected_status": "PROVED", "evidence.min_h": -0.25}


# -- walking a document ------------------------------------------------------------------

Path_ = tuple[Any, ...]  # a path into a JSON document: keys and list indices


def string_paths(doc: Any, *, keys: bool = True) -> list[tuple[Path_, str]]:
    """Every string of ``doc``: ``(path, "value")`` for string values and, with ``keys``,
    ``(path, "key")`` for object keys.

    Examples
    --------
    >>> string_paths({"a": ["x", 1], "b": {"c": "y"}})  # doctest: +NORMALIZE_WHITESPACE
    [(('a',), 'key'), (('a', 0), 'value'), (('b',), 'key'), (('b', 'c'), 'key'),
     (('b', 'c'), 'value')]
    """
    out: list[tuple[Path_, str]] = []

    def walk(node: Any, at: Path_) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                if keys:
                    out.append(((*at, k), "key"))
                walk(v, (*at, k))
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, (*at, i))
        elif isinstance(node, str):
            out.append((at, "value"))

    walk(doc, ())
    return out


def _number_paths(doc: Any) -> list[Path_]:
    out: list[Path_] = []

    def walk(node: Any, at: Path_) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, (*at, k))
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, (*at, i))
        elif isinstance(node, int | float) and not isinstance(node, bool):
            out.append(at)

    walk(doc, ())
    return out


def _get(doc: Any, at: Path_) -> Any:
    for part in at:
        doc = doc[part]
    return doc


def _set(doc: Any, at: Path_, value: Any) -> None:
    _get(doc, at[:-1])[at[-1]] = value


def _rename(doc: Any, at: Path_, new: str) -> None:
    parent = _get(doc, at[:-1])
    # Keep the order of keys: only the name changes.
    items = [(new if k == at[-1] else k, v) for k, v in parent.items()]
    parent.clear()
    parent.update(items)


def _markup(rng: random.Random, old: str) -> str:
    mark = "".join(rng.sample(MARKUP, rng.randint(1, 3)))
    return rng.choice([mark, mark + old, old + mark, old[:1] + mark + old[1:]])


# -- mutations ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepMutation:
    """One fuzzed input.

    ``files`` maps paths under the materialised folder to bytes; ``links`` maps paths to a
    special file to create there (``fifo``, ``dev_zero``, ``outside``: a symlink to a valid file
    of the same name outside the sweep folder); ``target`` is the path ``exercise`` reads.
    For a cache entry, ``key``, ``item`` and ``record`` are what was sealed.
    """

    kind: str
    files: tuple[tuple[str, bytes], ...]
    target: str
    links: tuple[tuple[str, str], ...] = ()
    key: str = ""
    item: str = ""
    record: dict[str, Any] | None = field(default=None, compare=False)


def _dumps(doc: Any) -> bytes:
    return (json.dumps(doc, indent=1) + "\n").encode("utf-8")


def _table_bytes(rows: list[dict[str, Any]], name: str) -> tuple[str, bytes]:
    """The rows as ``name`` (Parquet or JSON lines); JSON lines if pyarrow cannot write them."""
    if name.endswith(".parquet"):
        try:
            import io

            import pyarrow as pa
            import pyarrow.parquet as pq

            buf = io.BytesIO()
            pq.write_table(pa.Table.from_pylist(rows), buf)
            return name, buf.getvalue()
        except Exception:  # mixed types, huge integers: keep the mutation as JSON lines
            name = "sweep.jsonl"
    return name, "".join(json.dumps(r) + "\n" for r in rows).encode("utf-8")


def _sweep_files(man: dict[str, Any], rows: list[dict[str, Any]], *, table: str | None = None
                 ) -> tuple[tuple[str, bytes], ...]:
    name = table or (man.get("table") if isinstance(man, dict) else None)
    if not isinstance(name, str) or name not in ("sweep.parquet", "sweep.jsonl"):
        name = "sweep.jsonl"
    name, data = _table_bytes(rows, name)
    if isinstance(man, dict) and man.get("table") in ("sweep.parquet", "sweep.jsonl"):
        man = {**man, "table": name}
    return (("s/sweep.json", _dumps(man)), (f"s/{name}", data))


def _fresh_sweep(rng: random.Random) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    man, rows = copy.deepcopy(_BASE_SWEEP)
    man["table"] = rng.choice(["sweep.parquet", "sweep.jsonl"])
    return man, rows


def _sweep_status(rng: random.Random) -> SweepMutation:
    man, rows = _fresh_sweep(rng)
    row = rng.choice(rows)
    col = rng.choice([c for c in row if c.rsplit(".", 1)[-1] in
                      ("status", "corrected_status", "no_false_minimum")])
    row[col] = copy.deepcopy(rng.choice(_HOSTILE_STATUS))
    return SweepMutation("sweep_status", _sweep_files(man, rows), "s")


def _sweep_markup(rng: random.Random) -> SweepMutation:
    man, rows = _fresh_sweep(rng)
    for _ in range(rng.randint(1, 4)):
        which = rng.random()
        params = man.get("params")
        if which < 0.15 and isinstance(params, list):
            # A swept key's name, in the manifest and in every row alike.
            p = rng.choice(params)
            if isinstance(p, dict) and isinstance(p.get("path"), str):
                new = _markup(rng, p["path"])
                for r in rows:
                    if p["path"] in r:
                        _rename(r, (p["path"],), new)
                p["path"] = new
            continue
        doc = man if which < 0.5 else rng.choice(rows)
        spots = [(at, how) for at, how in string_paths(doc)
                 if not (doc is man and at[:1] == ("params",) and at[-1] == "path")]
        at, how = rng.choice(spots)
        if how == "key":
            _rename(doc, at, _markup(rng, at[-1]))
        else:
            _set(doc, at, _markup(rng, _get(doc, at)))
    return SweepMutation("sweep_markup", _sweep_files(man, rows), "s")


def _with_numbers(doc: Any, rng: random.Random) -> str:
    """``doc`` as JSON text with one number replaced by hostile JSON text."""
    spots = _number_paths(doc)
    at = rng.choice(spots)
    marker = "__apfcheck_number__"
    _set(doc, at, marker)
    return json.dumps(doc).replace(json.dumps(marker), rng.choice(_HOSTILE_NUMBERS), 1)


def _sweep_numbers(rng: random.Random) -> SweepMutation:
    man, rows = _fresh_sweep(rng)
    if rng.random() < 0.4:
        text = _with_numbers(man, rng).encode("utf-8")
        table, data = _table_bytes(rows, man["table"])
        man_text = text.replace(b'"sweep.parquet"', json.dumps(table).encode()) \
            if table != man["table"] else text
        return SweepMutation("sweep_numbers", (("s/sweep.json", man_text),
                                               (f"s/{table}", data)), "s")
    i = rng.randrange(len(rows))
    lines = [json.dumps(r) for r in rows]
    lines[i] = _with_numbers(rows[i], rng)
    man["table"] = "sweep.jsonl"
    return SweepMutation("sweep_numbers", (("s/sweep.json", _dumps(man)),
                                           ("s/sweep.jsonl", ("\n".join(lines) + "\n").encode())),
                         "s")


def _deep(rng: random.Random) -> bytes:
    n = rng.choice([1000, 10_000, 100_000])
    return ("[" * n + "]" * n).encode() if rng.random() < 0.5 else (
        '{"a":' * n + "1" + "}" * n).encode()


def _sweep_structure(rng: random.Random) -> SweepMutation:
    man, rows = _fresh_sweep(rng)
    files = dict(_sweep_files(man, rows))
    table = next(k for k in files if k != "s/sweep.json")
    case = rng.randrange(16)
    links: list[tuple[str, str]] = []
    if case == 0:
        files["s/sweep.json"] = _dumps(rng.choice([[], 1, "x", None, [man]]))
    elif case == 1:
        m = dict(man)
        del m[rng.choice(["params", "table", "base_scenario"])]
        files["s/sweep.json"] = _dumps(m)
    elif case == 2:
        m = dict(man, params=rng.choice([[], [1], [{}], [{"path": 1, "lo": 0, "hi": 1}],
                                         [{"path": "k", "lo": 1, "hi": 0}], {"a": 1}]))
        files["s/sweep.json"] = _dumps(m)
    elif case == 3:  # a table named outside the folder, or by an absolute path
        outside = rng.choice(["../outside/sweep.jsonl", "../../../../etc/passwd",
                              "/etc/passwd", "OUTSIDE_ABSOLUTE", "sweep.parquet/../../x",
                              "./sweep.jsonl", "", ".", "cache", "sweep.json"])
        files["outside/sweep.jsonl"] = files.pop(table) if table.endswith(".jsonl") else (
            "".join(json.dumps(r) + "\n" for r in rows).encode())
        files["s/sweep.json"] = _dumps(dict(man, table=outside))
    elif case == 4:  # the table is a symlink to a valid table outside the folder
        data = "".join(json.dumps(r) + "\n" for r in rows).encode()
        files.pop(table)
        files["outside/sweep.jsonl"] = data
        files["s/sweep.json"] = _dumps(dict(man, table="sweep.jsonl"))
        links.append(("s/sweep.jsonl", "outside"))
    elif case == 5:
        files.pop(table)
        links.append((table, rng.choice(["fifo", "dev_zero"])))
    elif case == 6:
        files.pop("s/sweep.json")
        links.append(("s/sweep.json", rng.choice(["fifo", "dev_zero"])))
    elif case == 7:
        data = files["s/sweep.json"]
        files["s/sweep.json"] = data[:rng.randrange(len(data))]
    elif case == 8:
        data = files[table]
        files[table] = data[:rng.randrange(len(data))]
    elif case == 9:
        files[table] = rng.randbytes(rng.choice([0, 1, 16, 4096]))
    elif case == 10:
        files[rng.choice(["s/sweep.json", table])] = _deep(rng)
    elif case == 11:  # rows that are not objects
        files.pop(table)
        files["s/sweep.jsonl"] = rng.choice([b"[1, 2]\n", b"1\n", b'"x"\n', b"null\n",
                                             b"{}\n{}\n"])
        files["s/sweep.json"] = _dumps(dict(man, table="sweep.jsonl"))
    elif case == 12:  # a byte-order mark, or bytes that are not UTF-8
        key = rng.choice(["s/sweep.json", table])
        files[key] = rng.choice([b"\xef\xbb\xbf", b"\xff\xfe", b"\x80"]) + files[key]
    elif case == 13:  # more rows than any sweep has
        files.pop(table)
        files["s/sweep.jsonl"] = b"{}\n" * 100_001
        files["s/sweep.json"] = _dumps(dict(man, table="sweep.jsonl"))
    elif case == 14:  # the manifest is a symlink out of the folder
        files["outside/sweep.json"] = files.pop("s/sweep.json")
        links.append(("s/sweep.json", "outside"))
    else:  # the manifest a folder, or missing
        files.pop("s/sweep.json")
        if rng.random() < 0.5:
            links.append(("s/sweep.json", "folder"))
    return SweepMutation("sweep_structure", tuple(files.items()), "s", tuple(links))


def _fresh_paving() -> dict[str, Any]:
    return copy.deepcopy(_BASE_PAVING)


def _paving_target(rng: random.Random) -> str:
    # Given as a file (``--paving FILE``), or found in a folder (``verify --where DIR``).
    return rng.choice(["s/p.json", "s"])


def _paving_status(rng: random.Random) -> SweepMutation:
    pv = _fresh_paving()
    rng.choice(pv["boxes"])["status"] = copy.deepcopy(rng.choice(_HOSTILE_PAVING_STATUS))
    return SweepMutation("paving_status", (("s/p.json", _dumps(pv)),), _paving_target(rng))


def _paving_markup(rng: random.Random) -> SweepMutation:
    pv = _fresh_paving()
    for _ in range(rng.randint(1, 4)):
        at, how = rng.choice([s for s in string_paths(pv) if s[0] != ("kind",)])
        if how == "key":
            _rename(pv, at, _markup(rng, at[-1]))
        else:
            _set(pv, at, _markup(rng, _get(pv, at)))
    return SweepMutation("paving_markup", (("s/p.json", _dumps(pv)),), _paving_target(rng))


def _paving_numbers(rng: random.Random) -> SweepMutation:
    text = _with_numbers(_fresh_paving(), rng).encode("utf-8")
    return SweepMutation("paving_numbers", (("s/p.json", text),), _paving_target(rng))


def _paving_structure(rng: random.Random) -> SweepMutation:
    pv = _fresh_paving()
    data = _dumps(pv)
    links: list[tuple[str, str]] = []
    files = {"s/p.json": data}
    case = rng.randrange(9)
    if case == 0:
        pv[rng.choice(["boxes", "domain", "params", "goals", "scenario", "depth"])] = \
            copy.deepcopy(rng.choice([None, 1, "x", [], {}, [None], {"k_rep": 1}]))
        files["s/p.json"] = _dumps(pv)
    elif case == 1:
        del pv[rng.choice(["boxes", "domain", "params", "goals", "scenario", "depth"])]
        files["s/p.json"] = _dumps(pv)
    elif case == 2:
        b = rng.choice(pv["boxes"])
        b[rng.choice(["bounds", "detail", "witness_params", "depth"])] = copy.deepcopy(
            rng.choice([None, 1, "x", [], {}, {"k_rep": [1]}, {"k_rep": "a"}]))
        files["s/p.json"] = _dumps(pv)
    elif case == 3:
        files["s/p.json"] = data[:rng.randrange(len(data))]
    elif case == 4:
        files["s/p.json"] = _deep(rng)
    elif case == 5:  # a paving in the folder that is a symlink out of it
        files["outside/p.json"] = files.pop("s/p.json")
        links.append(("s/p.json", "outside"))
        return SweepMutation("paving_structure", tuple(files.items()), "s", tuple(links))
    elif case == 6:
        files.pop("s/p.json")
        links.append(("s/p.json", rng.choice(["fifo", "dev_zero"])))
        return SweepMutation("paving_structure", tuple(files.items()), "s/p.json",
                             tuple(links))
    elif case == 7:  # domain and boxes that disagree, or an empty domain interval
        pv["domain"]["k_rep"] = rng.choice([[0.4, 0.1], [0.2, 0.2], [0.1], [0.1, 0.2, 0.3]])
        files["s/p.json"] = _dumps(pv)
    else:
        pv["params"] = rng.choice([["k_rep", "k_rep"], ["alpha"], ["k_rep", "rho0", "k_att"],
                                   [], ["rho0", "k_rep"]])
        files["s/p.json"] = _dumps(pv)
    return SweepMutation("paving_structure", tuple(files.items()), _paving_target(rng),
                         tuple(links))


def _cache_entry(rng: random.Random) -> SweepMutation:
    from apfcheck.sweep.run import CACHE_FORMAT, seal_cache_entry

    item, rec = _base_cache_record()
    key = f"{rng.getrandbits(256):064x}"
    body = json.loads(seal_cache_entry(key, item, rec))
    case = rng.randrange(12)
    reseal = False
    if case == 0:  # the edit: REFUTED to PROVED, the seal kept
        body["record"]["status"] = "PROVED"
    elif case == 1:
        body["record"][rng.choice(["duration_s", "evidence.min_h"])] = float(
            rng.choice(["nan", "inf", "-inf"]))
    elif case == 2:
        body["record"]["message"] = "\x1b[2J\x1b[31mforged" + rng.choice(MARKUP)
    elif case == 3:  # edited and re-sealed: a valid seal over a value outside the schema
        body["record"][rng.choice(["status", "corrected_status"])] = rng.choice(
            [*_HOSTILE_STATUS[:8], "ERROR", "INVALID"])
        reseal = True
    elif case == 4:
        body["record"]["evidence.x"] = rng.choice([float("nan"), 2**80])
        reseal = True
    elif case == 5:  # a sound entry copied under another key, or for another item
        if rng.random() < 0.5:
            body["key"] = f"{rng.getrandbits(256):064x}"
        else:
            body["item"] = "measure:equilibria"
        reseal = rng.random() < 0.5
    elif case == 6:  # written by other code
        body[rng.choice(["apfcheck_version", "code_sha256"])] = "0" * 8
        reseal = True
    elif case == 7:  # an old, unsealed entry
        body = dict(rec)
    elif case == 8:
        body["format"] = rng.choice(["apfcheck.sweep-cache/1", None, CACHE_FORMAT + " "])
    elif case == 9:  # whitespace only: the same content, which must still be accepted
        text = json.dumps(body, indent=rng.choice([None, 1, 4]), sort_keys=rng.random() < 0.5)
        return SweepMutation("cache_entry", (("cache.json", text.encode()),), "cache.json",
                             key=key, item=item, record=rec)
    elif case == 10:
        data = seal_cache_entry(key, item, rec)
        files = (("cache.json", rng.choice([data[:rng.randrange(len(data))],
                                             rng.randbytes(64), _deep(rng)])),)
        return SweepMutation("cache_entry", files, "cache.json", key=key, item=item, record=rec)
    else:
        return SweepMutation("cache_entry", (), "cache.json",
                             (("cache.json", rng.choice(["fifo", "dev_zero", "folder"])),),
                             key=key, item=item, record=rec)
    if reseal:  # as a forger would: the same canonical form, NaN and all
        canonical = json.dumps({k: v for k, v in body.items() if k != "sha256"},
                               sort_keys=True, separators=(",", ":"), ensure_ascii=True)
        body["sha256"] = hashlib.sha256(canonical.encode("ascii")).hexdigest()
    text = json.dumps(body, allow_nan=True)
    return SweepMutation("cache_entry", (("cache.json", text.encode()),), "cache.json",
                         key=key, item=item, record=rec)


_GENERATORS: dict[str, Callable[[random.Random], SweepMutation]] = {
    "sweep_status": _sweep_status,
    "sweep_markup": _sweep_markup,
    "sweep_numbers": _sweep_numbers,
    "sweep_structure": _sweep_structure,
    "paving_status": _paving_status,
    "paving_markup": _paving_markup,
    "paving_numbers": _paving_numbers,
    "paving_structure": _paving_structure,
    "cache_entry": _cache_entry,
}
#: Every mutation class of this module, in a fixed order.
KINDS = tuple(_GENERATORS)

_BASE_SWEEP = base_sweep()
_BASE_PAVING = base_paving()


def mutate(rng: random.Random, kind: str | None = None) -> SweepMutation:
    """One mutation of class ``kind`` (a random class when None), drawn from ``rng``."""
    kind = rng.choice(KINDS) if kind is None else kind
    return _GENERATORS[kind](rng)


def materialize(m: SweepMutation, folder: Path) -> Path:
    """Write ``m`` under the empty ``folder`` and return the path to read (``m.target``)."""
    folder = Path(folder)
    (folder / "s").mkdir(exist_ok=True)
    for name, data in m.files:
        if name == "s/sweep.json" and b"OUTSIDE_ABSOLUTE" in data:
            data = data.replace(b"OUTSIDE_ABSOLUTE",
                                json.dumps(str(folder / "outside" / "sweep.jsonl"))[1:-1]
                                .encode())
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    for name, what in m.links:
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if what == "fifo":
            os.mkfifo(path)
        elif what == "dev_zero":
            path.symlink_to("/dev/zero")
        elif what == "folder":
            path.mkdir()
        else:  # outside: the file of the same name in folder/outside
            path.symlink_to(folder / "outside" / Path(name).name)
    return folder / m.target


_NAMED = re.compile(r"^(sweep|paving|where|column|table)\b")


def exercise(m: SweepMutation, path: Path) -> str:
    """Read ``m`` (materialised at ``path``) the way apfcheck does; say what happened.

    Sweep folders and pavings go through :func:`apfcheck.sweep.where.load_where`, then the
    HTML section, each SVG and the Markdown section (:mod:`apfcheck.report`) are rendered and
    searched for markup (:func:`find_injection`). Returns ``loaded`` (rendered, nothing got
    through), ``rejected`` (a one-line :class:`~apfcheck.errors.InvalidArgument` naming the
    file or field), ``unnamed`` (a rejection that does not), or ``injected``. A cache entry
    goes through :func:`apfcheck.sweep.run.open_cache_entry`: ``refused``, ``accepted`` (the
    sealed record itself, unchanged) or ``forged`` (anything else accepted). Any other
    exception propagates: that is the finding.
    """
    from apfcheck.errors import InvalidArgument

    if m.kind == "cache_entry":
        from apfcheck.sweep.run import open_cache_entry

        record, why = open_cache_entry(path, m.key, m.item)
        if record is None:
            return "refused" if why is not None else "forged"  # a present file is never absent
        return "accepted" if record == m.record else "forged"
    from apfcheck.report.html import html_section
    from apfcheck.report.markdown import markdown_section
    from apfcheck.report.where import svg
    from apfcheck.sweep.where import load_where

    try:
        items = load_where(path)
    except InvalidArgument as err:
        text = str(err)
        return "rejected" if "\n" not in text and _NAMED.match(text) else "unnamed"
    page = html_section(items)
    figures = [svg(d, uid=str(i + 1)) for i, d in enumerate(items)]
    md = markdown_section([(d, f"where-{i + 1}.svg") for i, d in enumerate(items)])
    if find_injection(page) or any(find_injection(f) for f in figures):
        return "injected"
    if f"<{MARK_TAG}" in md:  # raw HTML in the Markdown
        return "injected"
    return "loaded"
