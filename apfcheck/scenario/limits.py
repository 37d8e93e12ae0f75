"""Every input limit of apfcheck, as data, and the checks that enforce them before work starts.

Each limit is one module constant; the loader, the validator, the simulator and ``verify`` read
it from here and nowhere else, and ``docs/limits.md`` lists every one of them with its value
(a unit test compares the two).  Three kinds of limit live here:

* *file limits*, enforced before the TOML parser sees a byte: regular files only, a size cap,
  and a linear pre-scan that rejects over-deep dotted keys and table headers and over-long keys
  (the stdlib parser takes quadratic time and memory on those);
* *count limits*, enforced by the validator (robots, trees, fires, steps, arena capacity);
* *work budgets*, enforced before a simulation allocates or ``verify`` builds expressions.
  They can be overridden (``--force`` on the command line, :func:`forced` in code), because a
  large machine may manage what the budget refuses.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import os
import re
import stat
from collections.abc import Iterator
from pathlib import Path

from apfcheck.errors import InvalidScenario

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_FIRES",
    "MAX_KEY_CHARS",
    "MAX_KEY_PARTS",
    "MAX_ROBOTS",
    "MAX_SHOWN_KEY_CHARS",
    "MAX_STEPS",
    "MAX_TREES",
    "MAX_VERIFY_REPELLERS",
    "SIM_BASE_BYTES",
    "SIM_MEMORY_BUDGET_BYTES",
    "SIM_WORK_BUDGET",
    "TOML_MAX_INT_DIGITS",
    "arena_capacity",
    "check_sim_budget",
    "check_verify_budget",
    "forced",
    "is_forced",
    "long_digit_run",
    "position",
    "prescan",
    "read_scenario_bytes",
    "shown_key",
    "sim_cost",
    "sim_memory_parts",
]

#: Largest scenario file read, in bytes (10,000 robots with listed starts take about 0.4 MB).
MAX_FILE_BYTES = 4_000_000
#: Most dot-separated parts in one key or table header (the deepest real key has 2).
MAX_KEY_PARTS = 16
#: Longest single key (one part of a dotted key), in characters.
MAX_KEY_CHARS = 128
#: Longest key shown in an error message; longer ones are cut and the message says so.
MAX_SHOWN_KEY_CHARS = 80
#: Python's limit on digits in an integer literal (``sys.int_info.default_max_str_digits``).
TOML_MAX_INT_DIGITS = 4300

#: ``robots.count`` upper bound.
MAX_ROBOTS = 10_000
#: Most ``[[trees]]`` entries.
MAX_TREES = 100_000
#: Most ``[[fires]]`` entries.
MAX_FIRES = 10_000
#: ``sim.steps`` and ``sim.startup_steps`` upper bound.
MAX_STEPS = 10_000_000

#: Peak memory (resident set) a simulation may take, estimated before allocating, in bytes.
SIM_MEMORY_BUDGET_BYTES = 2 * 1024**3
#: Resident memory of the process before a simulation allocates anything: Python, numpy,
#: scipy, numba and the loaded kernels (measured with benchmarks/bench_memory.py: 240 MiB with
#: the kernels cached, about 330 MiB while numba compiles them; 256 MiB is within 25 % of both).
SIM_BASE_BYTES = 256 * 1024**2
#: Force evaluations a simulation may need: steps x robots x (robots + repellers), summed over
#: the batch.  About 1.5 x 10^8 run per second on one core (measured with 300 robots seeking a
#: fire), so this is over ten minutes of simulation.
SIM_WORK_BUDGET = 10**11
#: Most static repellers (trees, and fires when they repel) ``verify`` builds the symbolic
#: potential for.  Building and compiling its gradient costs about 0.2 s per repeller
#: (measured: 100 trees 21 s, 1000 trees 231 s), so past this a claim's 60 s limit is spent
#: before any checking starts.
MAX_VERIFY_REPELLERS = 200

_FORCED: contextvars.ContextVar[bool] = contextvars.ContextVar("apfcheck_forced", default=False)


@contextlib.contextmanager
def forced() -> Iterator[None]:
    """Lift the work budgets (not the file or count limits) inside the ``with`` block.

    Examples
    --------
    >>> is_forced()
    False
    >>> with forced():
    ...     is_forced()
    True
    """
    token = _FORCED.set(True)
    try:
        yield
    finally:
        _FORCED.reset(token)


def is_forced() -> bool:
    """Whether the work budgets are lifted (inside :func:`forced`)."""
    return _FORCED.get()


def shown_key(key: str) -> str:
    """A user key as it appears in a message: one line, at most MAX_SHOWN_KEY_CHARS characters.

    Examples
    --------
    >>> shown_key("robots")
    'robots'
    >>> shown_key("a\\nb")
    "'a\\\\nb'"
    >>> shown_key("k" * 200)[-38:]
    '... (truncated, 200 characters in all)'
    """
    text = key if key.isprintable() and key.strip() == key and key else repr(key)
    if len(text) > MAX_SHOWN_KEY_CHARS:
        text = f"{text[:MAX_SHOWN_KEY_CHARS]}... (truncated, {len(key)} characters in all)"
    return text


# ---------------------------------------------------------------- reading the file

def read_scenario_bytes(path: Path, shown: str) -> bytes:
    """Read a scenario file: regular files only, at most MAX_FILE_BYTES, never blocking.

    ``shown`` is how the path appears in messages.  A FIFO, a device such as ``/dev/zero``, a
    socket or a folder is refused before anything is read (``O_NONBLOCK`` keeps opening a FIFO
    from waiting for a writer).
    """
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except FileNotFoundError:
        raise
    except IsADirectoryError:
        raise InvalidScenario("scenario", f"is a folder, not a scenario file: {shown}") from None
    except OSError as exc:
        raise InvalidScenario("scenario", f"cannot read {shown}: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise InvalidScenario("scenario", f"is a folder, not a scenario file: {shown}")
        if not stat.S_ISREG(info.st_mode):
            raise InvalidScenario("scenario", f"not a regular file (a FIFO, device or socket): "
                                  f"{shown}")
        if info.st_size > MAX_FILE_BYTES:
            raise InvalidScenario("scenario", f"file is {info.st_size} bytes, over the limit of "
                                  f"{MAX_FILE_BYTES} (MAX_FILE_BYTES): {shown}")
        chunks, total = [], 0
        # Read at most one byte past the limit, whatever fstat said (the file may grow).
        while total <= MAX_FILE_BYTES:
            chunk = os.read(fd, MAX_FILE_BYTES + 1 - total)
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > MAX_FILE_BYTES:
            raise InvalidScenario("scenario", f"file is over the limit of {MAX_FILE_BYTES} bytes "
                                  f"(MAX_FILE_BYTES): {shown}")
        return b"".join(chunks)
    except OSError as exc:
        raise InvalidScenario("scenario", f"cannot read {shown}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


# ---------------------------------------------------------------- the pre-scan

# Tokens that change the scanner's state when it reads a value.
_VALUE_TOKEN = re.compile(r'"""|\'\'\'|["\'#\[\]{},\n]')
_BARE = re.compile(r"[A-Za-z0-9_-]+")
_SPACE = re.compile(r"[ \t]*")
_BASIC_END = re.compile(r'(?:[^"\\\n]|\\.)*"')
_ML_BASIC_END = re.compile(r'(?:[^"\\]|\\.|"(?!""))*"""', re.S)
_DIGIT_RUN = re.compile(rf"[0-9_]{{{TOML_MAX_INT_DIGITS + 1},}}")


def position(text: str, pos: int) -> str:
    """``"line L, column C"`` of character offset ``pos`` in ``text`` (both from 1).

    Examples
    --------
    >>> position("a = 1\\nb = ", 10)
    'line 2, column 5'
    """
    line = text.count("\n", 0, pos) + 1
    col = pos - (text.rfind("\n", 0, pos) + 1) + 1
    return f"line {line}, column {col}"


_where = position


def long_digit_run(text: str) -> str | None:
    """Where the first integer literal longer than TOML_MAX_INT_DIGITS digits starts, if any."""
    m = _DIGIT_RUN.search(text)
    return _where(text, m.start()) if m else None


def prescan(text: str) -> None:
    """Reject what would make the TOML parser slow, in one linear pass over ``text``.

    Rejects a dotted key or table header of more than MAX_KEY_PARTS parts and a key part of
    more than MAX_KEY_CHARS characters, naming the line and column.  Anything else, valid or
    not, is left to the parser: this scan only has to be right on valid TOML and never slow.

    Examples
    --------
    >>> prescan('name = "a"\\n[sim]\\nsteps = 3')
    >>> prescan("a" + ".a" * 20 + " = 1")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidScenario: line 1, column 1: dotted key of 21 parts, over the limit...
    """
    n = len(text)
    pos = 0
    stack: list[str] = []  # open '[' / '{' of the value being read
    expect_key = True
    while pos < n:
        if expect_key:
            pos = _SPACE.match(text, pos).end()
            if pos >= n:
                break
            c = text[pos]
            if c in "\n\r":
                pos += 1
                continue
            if c == "#":
                end = text.find("\n", pos)
                pos = n if end < 0 else end + 1
                continue
            if c == "}" and stack and stack[-1] == "{":  # empty inline table
                stack.pop()
                expect_key = False
                pos += 1
                continue
            header = c == "[" and not stack
            start = pos
            if header:
                pos += 2 if text.startswith("[[", pos) else 1
            pos = _scan_key(text, pos, start, "table header" if header else "dotted key")
            if pos < 0:
                return  # not a key: the parser reports the syntax error
            if header:
                expect_key = False  # the rest of the line is ']' and a comment
                continue
            if pos < n and text[pos] == "=":
                pos += 1
                expect_key = False
                continue
            return
        m = _VALUE_TOKEN.search(text, pos)
        if m is None:
            break
        tok, pos = m.group(), m.end()
        if tok in ('"""', "'''"):
            if tok == '"""':  # escapes such as \" may sit next to quotes
                e = _ML_BASIC_END.match(text, pos)
                end = -1 if e is None else e.end() - 3
            else:
                end = text.find(tok, pos)
            if end < 0:
                return
            pos = end + 3
            while text.startswith(tok[0], pos):  # up to two quotes may end the content
                pos += 1
        elif tok == '"':
            e = _BASIC_END.match(text, pos)
            if e is None:
                return
            pos = e.end()
        elif tok == "'":
            end = text.find("'", pos)
            if end < 0:
                return
            pos = end + 1
        elif tok == "#":
            end = text.find("\n", pos)
            pos = n if end < 0 else end
        elif tok in "[{":
            stack.append(tok)
            if tok == "{":
                expect_key = True
        elif tok in "]}":
            if stack:
                stack.pop()
        elif tok == ",":
            if stack and stack[-1] == "{":
                expect_key = True
        elif tok == "\n" and not stack:
            expect_key = True


def _scan_key(text: str, pos: int, start: int, what: str) -> int:
    """Scan one (dotted) key from ``pos``; return where it ends, or -1 if it is not a key."""
    n = len(text)
    parts = 0
    while True:
        pos = _SPACE.match(text, pos).end()
        if pos >= n:
            return -1
        c = text[pos]
        if c == '"':
            m = _BASIC_END.match(text, pos + 1)
            if m is None:
                return -1
            part_len, end = m.end() - pos - 2, m.end()
        elif c == "'":
            e = text.find("'", pos + 1)
            nl = text.find("\n", pos + 1)
            if e < 0 or 0 <= nl < e:
                return -1
            part_len, end = e - pos - 1, e + 1
        else:
            m = _BARE.match(text, pos)
            if m is None:
                return -1
            part_len, end = m.end() - pos, m.end()
        parts += 1
        if part_len > MAX_KEY_CHARS:
            raise InvalidScenario(_where(text, pos), f"key of {part_len} characters, over the "
                                  f"limit of {MAX_KEY_CHARS} (MAX_KEY_CHARS): "
                                  f"{shown_key(text[pos:end])}")
        if parts > MAX_KEY_PARTS:
            # Count the rest cheaply, for the message only.
            line_end = text.find("\n", pos)
            rest = text[pos:line_end if line_end >= 0 else n]
            total = parts + rest.split("=")[0].split("]")[0].count(".")
            head = text[start:min(pos, start + 40)]
            raise InvalidScenario(_where(text, start), f"{what} of {total} parts, over the "
                                  f"limit of {MAX_KEY_PARTS} (MAX_KEY_PARTS), starting "
                                  f"{head!r}")
        pos = _SPACE.match(text, end).end()
        if pos < n and text[pos] == ".":
            pos += 1
            continue
        return pos


# ---------------------------------------------------------------- work budgets

def sim_cost(*, robots: int, steps: int, repellers: int, fires: int, batch: int = 1,
             record: bool = True, allocation: str = "nearest-energy",
             filter: str = "none") -> tuple[int, int]:
    """Estimated ``(bytes, force evaluations)`` of simulating ``batch`` equal scenarios.

    The bytes estimate the peak resident memory of the process, as
    ``benchmarks/bench_memory.py`` measures it (within 25 % from 100 to 10,000 robots): the
    sum of :func:`sim_memory_parts`.

    Examples
    --------
    >>> sim_cost(robots=5, steps=3000, repellers=2, fires=3)[1]
    105000
    >>> nbytes = sim_cost(robots=10_000, steps=20, repellers=0, fires=100, record=False)[0]
    >>> round(nbytes / 2**30, 2)
    1.19
    """
    parts = sim_memory_parts(robots=robots, steps=steps, repellers=repellers, fires=fires,
                             batch=batch, record=record, allocation=allocation, filter=filter)
    return sum(parts.values()), batch * steps * robots * (robots + repellers)


def sim_memory_parts(*, robots: int, steps: int, repellers: int, fires: int, batch: int = 1,
                     record: bool = True, allocation: str = "nearest-energy",
                     filter: str = "none") -> dict[str, int]:
    """The estimated peak memory of a simulation, in bytes, by what takes it.

    ``process``: SIM_BASE_BYTES. Per scenario of the batch: ``pair flags`` (2 N^2 bytes),
    ``tables`` (per robot, fire and step), ``traces`` when ``record`` (nine doubles per robot
    and step, kept twice while the results copy them, then drawn), the ``robotarium QP``'s
    work arrays (``filter="robotarium"``: its Gram matrix alone is 8 M^2 bytes for M = N (N -
    1) / 2 rows) or the ``cbf rows``. Once per batch, the ``nearest-energy`` ``assignment``
    costs (each burning fire offered ceil(N / F) times: about N (N + F) doubles, built one
    scenario at a time). Fitted to ``benchmarks/bench_memory.py``.

    Examples
    --------
    >>> parts = sim_memory_parts(robots=200, steps=10, repellers=0, fires=1, record=False,
    ...                          filter="robotarium")
    >>> max(parts, key=parts.get)
    'robotarium QP'
    """
    n = robots
    parts = {"process": SIM_BASE_BYTES,
             "pair flags": batch * 2 * n * n,
             "tables": batch * (n * max(repellers, 1) + 8 * (steps + 1) + 8 * 64 * (n + fires))}
    if record:
        parts["traces"] = batch * (2 * 8 * (steps + 1) * (9 * n + fires) + _PLOT_ROBOT_BYTES * n
                                   + _PLOT_POINT_BYTES * n * (steps + 1)) + _PLOT_BYTES
    if filter == "robotarium":
        m = n * (n - 1) // 2
        parts["robotarium QP"] = batch * (8 * m * m + 16 * n * m + 32 * m + 64 * n)
    elif filter == "cbf":
        parts["cbf rows"] = batch * _CBF_ROW_BYTES * (n * (n - 1) // 2 + n * repellers)
    if allocation == "nearest-energy" and fires:
        parts["assignment"] = 8 * n * (n + fires)
    return parts


# Drawing the traces (simulate --plot): matplotlib itself, per robot's lines, per point
# (least squares over the recorded runs of bench_memory.py).
_PLOT_BYTES = 36 * 1024**2
_PLOT_ROBOT_BYTES = 8 * 1024
_PLOT_POINT_BYTES = 32
# The linear CBF filter's rows (robot pairs and robot-tree pairs), built in Python each step.
_CBF_ROW_BYTES = 128
# The scenario key to name when a part of the memory estimate dominates it.
_PART_KEYS = {"pair flags": "robots.count", "robotarium QP": "sim.filter",
              "cbf rows": "sim.filter", "assignment": "sim.allocation"}


def check_sim_budget(*, robots: int, steps: int, repellers: int, fires: int, batch: int = 1,
                     record: bool = True, allocation: str = "nearest-energy",
                     filter: str = "none") -> None:
    """Refuse a simulation over SIM_MEMORY_BUDGET_BYTES or SIM_WORK_BUDGET, unless forced.

    Raises
    ------
    InvalidScenario
        Naming the limit, the estimate (and what takes most of the memory) and ``--force``.

    Examples
    --------
    >>> check_sim_budget(robots=10_000, steps=10_000_000, repellers=0,
    ...                  fires=1)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidScenario: sim.steps: 10000 robots x 10000000 steps need about ...
    """
    if is_forced():
        return
    parts = sim_memory_parts(robots=robots, steps=steps, repellers=repellers, fires=fires,
                             batch=batch, record=record, allocation=allocation, filter=filter)
    nbytes, work = sim_cost(robots=robots, steps=steps, repellers=repellers, fires=fires,
                            batch=batch, record=record, allocation=allocation, filter=filter)
    what = f"{robots} robots x {steps} steps" + (f" x {batch} scenarios" if batch > 1 else "")
    if nbytes > SIM_MEMORY_BUDGET_BYTES:
        top = max(parts, key=parts.get)
        raise InvalidScenario(_PART_KEYS.get(top, "sim.steps"),
                              f"{what} need about {nbytes:.2g} bytes ({top} {parts[top]:.2g}), "
                              f"over the budget of {SIM_MEMORY_BUDGET_BYTES} "
                              "(SIM_MEMORY_BUDGET_BYTES); pass --force to run anyway")
    if work > SIM_WORK_BUDGET:
        raise InvalidScenario("sim.steps", f"{what} need about {work:.2g} force evaluations, "
                              f"over the budget of {SIM_WORK_BUDGET:.0e} (SIM_WORK_BUDGET); "
                              "pass --force to run anyway")


def check_verify_budget(scenario) -> None:  # type: ignore[no-untyped-def]
    """Refuse, unless forced, a scenario whose symbolic potential ``verify`` cannot build in
    reasonable time (more than MAX_VERIFY_REPELLERS static repellers), or whose own episode
    is over the simulation budget."""
    if is_forced():
        return
    p = scenario.potential
    reps = len(scenario.trees) + (len(scenario.fires) * len(p.fire_rho0) if p.fires_repel else 0)
    if reps > MAX_VERIFY_REPELLERS:
        raise InvalidScenario("trees", f"{reps} static repellers (trees, and fires when they "
                              f"repel), over the limit of {MAX_VERIFY_REPELLERS} "
                              "(MAX_VERIFY_REPELLERS) verify builds symbolic expressions for; "
                              "pass --force to try anyway")
    check_sim_budget(robots=scenario.robots.count,
                     steps=scenario.sim.steps + scenario.sim.startup_steps, repellers=reps,
                     fires=len(scenario.fires), record=True,
                     allocation=scenario.sim.allocation, filter=scenario.sim.filter)


def arena_capacity(bounds: tuple[float, float, float, float], radius: float) -> int:
    """Most robot bodies of ``radius`` that fit in the arena without touching (an upper bound).

    The centres lie in the arena shrunk by ``radius`` (a W x H rectangle) at mutual distance
    at least d = 2 radius.  Oler's inequality bounds their number for any convex region:
    ``N <= (2 / sqrt(3)) W H / d^2 + (W + H) / d + 1``.

    Examples
    --------
    >>> arena_capacity((-1.0, 1.0, -1.0, 1.0), 0.055)
    376
    >>> arena_capacity((-1.0, 1.0, -1.0, 1.0), 1.5)
    0
    """
    xmin, xmax, ymin, ymax = bounds
    w, h = (xmax - xmin) - 2 * radius, (ymax - ymin) - 2 * radius
    if w < 0 or h < 0:
        return 0
    d = 2 * radius
    return int((2 / math.sqrt(3)) * w * h / (d * d) + (w + h) / d + 1)
