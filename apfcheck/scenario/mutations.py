"""Seeded mutations of scenario files: the input classes the loader must survive.

``benchmarks/fuzz_scenarios.py`` writes thousands of these and loads each in process; the
property tests (``tests/properties/test_scenario_fuzz.py``) draw the same classes through
Hypothesis.  Each class is a function of a :class:`random.Random`, so a (seed, index) pair
always gives the same file.  The classes: huge integers and floats, dotted keys and headers
10^4-10^5 deep, 10^4-10^6 robots or trees, a byte-order mark, control characters, NaN and inf,
wrong types, duplicate keys, truncations, random bytes and special files (FIFO, device, folder,
symlinks); and for expressions: large literals, complex values, deep ``min``/``max`` and
towers.

Examples
--------
>>> import random
>>> m = mutate(random.Random(3), "huge_int")
>>> m.kind, m.data[:10]
('huge_int', b'name = "pa')
"""

from __future__ import annotations

import os
import random
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

__all__ = ["KINDS", "Mutation", "materialize", "mutate"]


def _preset(name: str) -> str:
    return resources.files("apfcheck.scenario").joinpath(f"presets/{name}.toml").read_text(
        encoding="utf-8")


_PRESETS = {name: _preset(name) for name in ("paper", "paper-code")}


@dataclass(frozen=True)
class Mutation:
    """One fuzzed input: file bytes, or a special file (``special`` names its type)."""

    kind: str
    data: bytes = b""
    special: str | None = None


def _base(rng: random.Random) -> str:
    return _PRESETS[rng.choice(sorted(_PRESETS))]


def _lines(rng: random.Random) -> list[str]:
    return _base(rng).splitlines(keepends=True)


def _value_line_indices(lines: list[str]) -> list[int]:
    return [i for i, line in enumerate(lines) if " = " in line and not line.startswith("#")]


def _replace_value(rng: random.Random, value: str) -> bytes:
    lines = _lines(rng)
    i = rng.choice(_value_line_indices(lines))
    key = lines[i].split(" = ")[0]
    lines[i] = f"{key} = {value}\n"
    return "".join(lines).encode()


def _huge_int(rng: random.Random) -> bytes:
    digits = rng.choice([4301, 5000, 20_000, 100_000])
    sign = rng.choice(["", "-", "+"])
    return _replace_value(rng, sign + "9" * digits)


def _huge_float(rng: random.Random) -> bytes:
    value = rng.choice([
        "1e99999", "-1e400", "1" + "0" * rng.choice([400, 5000, 50_000]) + ".5",
        "0." + "0" * 5000 + "1", "1e-400", "1.7976931348623159e308",
    ])
    return _replace_value(rng, value)


def _deep_key(rng: random.Random) -> bytes:
    depth = rng.choice([10_000, 20_000, 50_000, 100_000])
    key = ".".join([rng.choice(["a", "sim", "robots", '"q"'])] * depth)
    where = rng.choice(["top", "sim", "inline"])
    base = _base(rng)
    if where == "top":
        return (f"{key} = 1\n" + base).encode()
    if where == "inline":
        return (base + f"\nextra = {{{key} = 1}}\n").encode()
    return (base + f"\n[sim]\n{key} = 1\n").encode()


def _deep_header(rng: random.Random) -> bytes:
    depth = rng.choice([10_000, 20_000, 50_000, 100_000])
    header = ".".join(["a"] * depth)
    brackets = rng.choice([("[", "]"), ("[[", "]]")])
    return (_base(rng) + f"\n{brackets[0]}{header}{brackets[1]}\nx = 1\n").encode()


def _many_robots(rng: random.Random) -> bytes:
    n = rng.choice([10_000, 10_001, 100_000, 1_000_000])
    battery = ", ".join(["50.0"] * min(n, 200_000))
    return (f'name = "swarm"\n[robots]\ncount = {n}\nradius = 0.001\n'
            f"battery = [{battery}]\n").encode()


def _many_robots_listed(rng: random.Random) -> bytes:
    n = rng.choice([10_000, 20_000])
    side = int(n**0.5) + 1
    pts = [f"[{-0.99 + 1.98 * (k % side) / side:.5f}, {-0.99 + 1.98 * (k // side) / side:.5f}]"
           for k in range(n)]
    if rng.random() < 0.5:  # one overlapping pair somewhere
        j = rng.randrange(1, n)
        pts[j] = pts[j - 1]
    return (f'name = "swarm"\n[robots]\ncount = {n}\nradius = 0.002\n'
            f"battery = [{', '.join(['50.0'] * n)}]\npositions = [{', '.join(pts)}]\n").encode()


def _many_trees(rng: random.Random) -> bytes:
    n = rng.choice([10_000, 30_007, 100_000, 1_000_000])
    if n > 100_000:  # the file alone would be ~45 MB: write a prefix, the size cap applies
        n_written = 100_000
    else:
        n_written = n
    inline = rng.random() < 0.5
    parts = ['name = "forest"\n']
    if inline:
        items = ", ".join(f"{{center = [{rng.uniform(-0.9, 0.9):.4f}, "
                          f"{rng.uniform(-0.9, 0.9):.4f}], radius = 0.001}}"
                          for _ in range(n_written))
        parts.append(f"trees = [{items}]\n")
    else:
        parts.extend(f"[[trees]]\ncenter = [{rng.uniform(-0.9, 0.9):.4f}, "
                     f"{rng.uniform(-0.9, 0.9):.4f}]\nradius = 0.001\n" for _ in range(n_written))
    return "".join(parts).encode()


def _bom(rng: random.Random) -> bytes:
    text = _base(rng).encode()
    at = 0 if rng.random() < 0.7 else rng.randrange(len(text))
    return text[:at] + b"\xef\xbb\xbf" * rng.choice([1, 2]) + text[at:]


_CONTROL = ["\x1b", "\x07", "\r", "\n", "\x00", "\x08", "\x7f", "\x1b[2J", "\u2028", "\t"]


def _control_chars(rng: random.Random) -> bytes:
    lines = _lines(rng)
    char = rng.choice(_CONTROL)
    how = rng.choice(["raw", "escaped", "key"])
    i = rng.choice(_value_line_indices(lines))
    key, value = lines[i].rstrip("\n").split(" = ", 1)
    if how == "escaped":
        esc = "".join(f"\\u{ord(c):04x}" for c in char)
        lines[0] = f'name = "fire{esc}one"\n'
    elif how == "key":
        lines[i] = f'"{key}{char}" = {value}\n'
    else:
        lines[i] = f"{key} = {value}{char}\n"
    return "".join(lines).encode()


def _nan_inf(rng: random.Random) -> bytes:
    return _replace_value(rng, rng.choice(["nan", "inf", "-inf", "+nan", "[nan, 0.0]",
                                           "[inf, inf]", "-nan"]))


def _wrong_type(rng: random.Random) -> bytes:
    return _replace_value(rng, rng.choice([
        '"text"', "true", "[]", "{}", "[[1, 2], [3]]", "1979-05-27T07:32:00Z", "07:32:00",
        "1979-05-27", '{a = 1}', '[1, "a", true]', "0x1F", "0o17", "0b101", "''", '""',
        "[{center = [0.0, 0.0]}]",
    ]))


def _duplicate(rng: random.Random) -> bytes:
    lines = _lines(rng)
    if rng.random() < 0.5:
        i = rng.choice(_value_line_indices(lines))
        lines.insert(i + 1, lines[i])
    else:
        headers = [i for i, line in enumerate(lines) if line.startswith("[") and
                   not line.startswith("[[")]
        i = rng.choice(headers)
        lines.append("\n" + lines[i])
    return "".join(lines).encode()


def _truncation(rng: random.Random) -> bytes:
    data = _base(rng).encode()
    return data[:rng.randrange(len(data))]


def _random_bytes(rng: random.Random) -> bytes:
    n = rng.choice([0, 1, 7, 100, 4096, 100_000])
    if rng.random() < 0.5:
        return rng.randbytes(n)
    alphabet = b'[]{}="\'.,#\n -+0123456789eEnaiftrue_\\xyz'
    return bytes(rng.choice(alphabet) for _ in range(n))


def _byte_edit(rng: random.Random) -> bytes:
    data = bytearray(_base(rng).encode())
    for _ in range(rng.randint(1, 8)):
        at = rng.randrange(len(data) + 1)
        if rng.random() < 0.5 and at < len(data):
            del data[at:at + rng.randint(1, 16)]
        else:
            data[at:at] = rng.choice([b"[", b"]", b"=", b'"', b"'", b".", b",", b"#", b"\n",
                                      b"{", b"}", b"nan", b"inf", b"\\", b"\xff", b"\xc3",
                                      rng.randbytes(3), b"1e999", b'"""'])
    return bytes(data)


def _long_key(rng: random.Random) -> bytes:
    n = rng.choice([200, 1000, 100_000])
    key = rng.choice(["k" * n, '"' + "x" * n + '"', "'" + "y" * n + "'"])
    where = rng.choice(["top", "robots"])
    base = _base(rng)
    return (f"{key} = 1\n" + base if where == "top" else base + f"\n[robots]\n{key} = 1\n"
            ).encode()


def _empty_key(rng: random.Random) -> bytes:
    return (_base(rng) + rng.choice(['\n"" = 1\n', "\n[sim]\n'' = 2\n", '\n[""]\n'])).encode()


# ------------------------------------------------------------------ expression classes
# Hostile formulas for ``[potential] expression`` and ``[[lyapunov]] expression``:
# constants past the simulator's 64-bit integers, complex values, min/max with many operands
# or much work, and towers of exp and variable powers. Some are valid on purpose, so the
# accepted side of each bound is exercised too.

def _with_expression(rng: random.Random, potential: str | None, lyapunov: str | None = None,
                     dynamics: str = "single-integrator") -> bytes:
    text = _base(rng)
    if potential is not None:
        text = text.replace("[potential]\n", "[potential]\nrepulsive = \"expression\"\n"
                            f"expression = \"{potential}\"\n", 1)
    if lyapunov is not None:
        text += (f'\n[[lyapunov]]\nid = "V"\nexpression = "{lyapunov}"\n'
                 f'dynamics = "{dynamics}"\n')
    return text.encode()


def _expression_or_candidate(rng: random.Random, potential: str, candidate: str) -> bytes:
    if rng.random() < 0.7:
        return _with_expression(rng, potential)
    return _with_expression(rng, None, candidate,
                            rng.choice(["single-integrator", "unicycle"]))


def _expr_large_literal(rng: random.Random) -> bytes:
    k = rng.choice([15, 17, 18, 19, 20, 30, 100, 300])
    big = f"1e{k}"
    n = rng.choice([2, 15, 50, 300])
    potential = rng.choice([
        f"{big}*k_rep*(1/rho - 1/rho0)^2", f"{big}^2*rho", "*".join([big] * n) + "*rho",
        f"1e9*1e{k}*rho", f"0.{'1234567890' * rng.choice([1, 2, 3])}*rho^0.123456789012",
        f"1e-{k}*exp(-rho)", f"(1e{min(k, 17)}*rho)^64", "((1e9*rho)^64)^64",
        f"exp({10 ** min(k, 17)}*log(3))*rho", f"k_rep/rho^64*{big}",
    ])
    candidate = rng.choice([f"{big}*U", f"(x - gx)^2*{big}^2", "((1e9*(x-gx))^64)^64"])
    return _expression_or_candidate(rng, potential, candidate)


def _expr_complex(rng: random.Random) -> bytes:
    potential = rng.choice([
        "sqrt(-1)*rho", "sqrt(-rho)", "k_rep*log(-2)/rho", "(-8)^(1/3)*rho",
        "sqrt(rho - 5)", "log(rho - 0.5)", "k_rep*sqrt(rho0 - rho)",
        "piecewise(sqrt(rho0 - rho), rho <= rho0, 0)", "sqrt(-rho)*sqrt(-rho)",
        "(rho - 1)^0.5", "exp(1/rho)", "k_rep/(rho - rho0)", "1/d_goal", "log(d_goal)",
    ])
    candidate = rng.choice(["sqrt(-1)*U", "sqrt(-U)", "sqrt(x - 5)", "log(U)",
                            "sqrt(U)", "(x - gx)^2 + sqrt(-(y - gy)^2 - 1)", "1/(x - gx)"])
    return _expression_or_candidate(rng, potential, candidate)


def _expr_deep_max(rng: random.Random) -> bytes:
    n = rng.choice([2, 3, 8, 9, 20, 149, 300])
    fn = rng.choice(["max", "min"])
    ops = [f"sin({k}*rho)" for k in range(1, n + 1)]
    shape = rng.choice(["flat", "nested", "product", "sum", "many"])
    if shape == "flat":
        potential = f"{fn}({', '.join(ops)})"
    elif shape == "nested":  # SymPy merges nested calls of one function
        half = max(1, n // 2)
        potential = f"{fn}({fn}({', '.join(ops[:half])}), {fn}({', '.join(ops[half:] or ['0'])}))"
    elif shape == "product":
        potential = "*".join(ops[: min(n, 150)])
    elif shape == "sum":
        potential = "+".join(ops[: min(n, 150)])
    else:  # many small kinks
        potential = "+".join(f"max({o}, 0)" for o in ops[: min(n, 60)])
    potential = potential[:2100]
    candidate = f"{fn}({', '.join(f'(x - {k / 10})^2' for k in range(n))})"[:2100]
    return _expression_or_candidate(rng, potential, candidate)


def _expr_tower(rng: random.Random) -> bytes:
    n = rng.choice([2, 3, 4, 5, 10, 39])
    var = rng.choice(["rho", "d_goal", "rho0", "(rho + 1)"])
    potential = rng.choice([
        "^".join([var] * n), "exp(" * n + "rho" + ")" * n, "exp(-" * n + "rho" + ")" * n,
        "(" * n + "rho" + "^2)" * n, f"rho^(rho^{n})", "k_rep*" + "^".join(["rho"] * n),
    ])
    candidate = rng.choice(["^".join(["(x - gx)"] * n), "exp(" * n + "U" + ")" * n])
    return _expression_or_candidate(rng, potential, candidate)


_EXPRESSION_GENERATORS: dict[str, Callable[[random.Random], bytes]] = {
    "expr_large_literal": _expr_large_literal,
    "expr_complex": _expr_complex,
    "expr_deep_max": _expr_deep_max,
    "expr_tower": _expr_tower,
}


def _special(rng: random.Random) -> Mutation:
    return Mutation("special_file", special=rng.choice(
        ["fifo", "dev_zero", "dev_null", "folder", "symlink_dev_zero", "dangling_symlink",
         "dev_urandom"]))


_GENERATORS: dict[str, Callable[[random.Random], bytes]] = {
    "huge_int": _huge_int,
    "huge_float": _huge_float,
    "deep_key": _deep_key,
    "deep_header": _deep_header,
    "many_robots": _many_robots,
    "many_robots_listed": _many_robots_listed,
    "many_trees": _many_trees,
    "bom": _bom,
    "control_chars": _control_chars,
    "nan_inf": _nan_inf,
    "wrong_type": _wrong_type,
    "duplicate_key": _duplicate,
    "truncation": _truncation,
    "random_bytes": _random_bytes,
    "byte_edit": _byte_edit,
    "long_key": _long_key,
    "empty_key": _empty_key,
    **_EXPRESSION_GENERATORS,
}
#: Every mutation class, in a fixed order.
KINDS = (*_GENERATORS, "special_file")


def mutate(rng: random.Random, kind: str | None = None) -> Mutation:
    """One mutation of class ``kind`` (a random class when None), drawn from ``rng``."""
    kind = rng.choice(KINDS) if kind is None else kind
    if kind == "special_file":
        return _special(rng)
    return Mutation(kind, _GENERATORS[kind](rng))


def materialize(m: Mutation, folder: Path) -> Path:
    """Write ``m`` under ``folder`` (which must be empty of the names used) and return its path.

    Special files: a FIFO, ``/dev/zero``, ``/dev/null``, ``/dev/urandom``, a folder, a symlink
    to ``/dev/zero`` and a dangling symlink.
    """
    folder = Path(folder)
    path = folder / "scenario.toml"
    if m.special is None:
        path.write_bytes(m.data)
        return path
    if m.special == "fifo":
        os.mkfifo(path)
    elif m.special == "folder":
        path.mkdir()
    elif m.special == "symlink_dev_zero":
        path.symlink_to("/dev/zero")
    elif m.special == "dangling_symlink":
        path.symlink_to(folder / "missing.toml")
    else:
        return Path({"dev_zero": "/dev/zero", "dev_null": "/dev/null",
                     "dev_urandom": "/dev/urandom"}[m.special])
    return path
