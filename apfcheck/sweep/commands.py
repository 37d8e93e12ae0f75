"""``apfcheck sweep``: claims and measures over a grid or sample of scenario keys, on Dask.

Thin: validates every option against the base scenario (bad input exits 4 before any cluster
starts), then hands the points to :func:`apfcheck.sweep.run.run_sweep`. Dask is imported only
when a sweep actually runs, so ``apfcheck --help`` stays fast. A ``--scheduler`` address is
checked before Dask sees it (:func:`check_scheduler`): Dask itself retries a refused
connection for 30 s and waits forever on a port that accepts but never answers.
"""

from __future__ import annotations

import contextlib
import socket
import threading
from pathlib import Path
from typing import Annotated
from urllib.parse import urlsplit

import typer

from apfcheck.errors import InvalidArgument
from apfcheck.sweep.limits import SCHEDULER_TIMEOUT_S

__all__ = ["SCHEDULER_SCHEMES", "check_scheduler", "check_workers", "register", "start_client",
           "usable_cores"]

#: Protocols of a ``--scheduler`` address (``HOST:PORT`` alone means ``tcp://``).
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss")


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity where the system tells it).

    Examples
    --------
    >>> usable_cores() >= 1
    True
    """
    from apfcheck.claims.parallel import default_workers  # one rule for verify and sweep

    return default_workers()


def check_workers(workers: int | None, *, force: bool = False) -> None:
    """Refuse ``--workers`` below 1, or above the usable cores unless ``force``.

    Each worker is a process; a million of them would exhaust the machine before the first
    point runs.

    Examples
    --------
    >>> check_workers(10**6)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: workers: 1000000 worker processes, more than the ... cores ...
    >>> check_workers(10**6, force=True)
    """
    if workers is None:
        return
    if workers < 1:
        raise InvalidArgument(f"workers: expected an integer >= 1, got {workers}")
    cores = usable_cores()
    if workers > cores and not force:
        raise InvalidArgument(f"workers: {workers} worker processes, more than the {cores} "
                              "cores of this machine; pass --force to start them anyway")


def _split_address(address: str) -> tuple[str, str, int]:
    """``(address with its protocol, host, port)``, or InvalidArgument for a malformed one."""
    text = address.strip()
    if "://" not in text:
        text = "tcp://" + text  # Dask's own default
    scheme = text.split("://", 1)[0].lower()
    if scheme not in SCHEDULER_SCHEMES:
        raise InvalidArgument(f"scheduler: unknown protocol {scheme!r} in {address!r}; "
                              f"expected {'://, '.join(SCHEDULER_SCHEMES)}:// followed by "
                              "HOST:PORT")
    try:
        parts = urlsplit(text)
        host, port = parts.hostname, parts.port
    except ValueError:
        host = port = None
    if not host or port is None or parts.path not in ("", "/") or parts.query:
        raise InvalidArgument(f"scheduler: expected {scheme}://HOST:PORT, got {address!r}")
    return text, host, port


def _tcp_reachable(host: str, port: int, timeout: float) -> str | None:
    """None when ``host:port`` accepts a TCP connection within ``timeout`` s, else why not.

    The name lookup runs in the same daemon thread, so a resolver that hangs cannot hold the
    command past ``timeout`` either.
    """
    outcome: list[str | None] = []

    def attempt() -> None:
        try:
            socket.create_connection((host, port), timeout=timeout).close()
            outcome.append(None)
        except ConnectionRefusedError:
            outcome.append("connection refused (no Dask scheduler listens there)")
        except socket.gaierror as exc:
            outcome.append(f"cannot resolve host {host!r} ({exc.strerror})")
        except TimeoutError:
            outcome.append(f"no answer within {timeout:g} s (SCHEDULER_TIMEOUT_S); is the host "
                           "reachable?")
        except OSError as exc:
            outcome.append(exc.strerror or type(exc).__name__)

    t = threading.Thread(target=attempt, name="apfcheck-scheduler-probe", daemon=True)
    t.start()
    t.join(timeout + 1.0)
    if not outcome:
        return f"no answer within {timeout:g} s (SCHEDULER_TIMEOUT_S); is the host reachable?"
    return outcome[0]


def _dask_handshake(address: str, timeout: float) -> str | None:
    """None when ``address`` answers Dask's greeting within ``timeout`` s, else why not."""
    import asyncio

    from distributed.comm import connect
    from distributed.security import Security

    # The TLS settings a Client would use (Dask's configuration), so a tls:// scheduler that
    # the Client can reach passes the probe too.
    connection_args = Security().get_connection_args("client")

    async def greet() -> None:
        comm = await asyncio.wait_for(connect(address, timeout=timeout, **connection_args),
                                      timeout)
        await comm.close()

    try:
        asyncio.run(greet())
    except TimeoutError:
        return (f"accepted the connection but did not answer as a Dask scheduler within "
                f"{timeout:g} s (SCHEDULER_TIMEOUT_S)")
    except Exception as exc:  # a TLS error, a reset, a garbled greeting: not a scheduler
        why = " ".join(f"{type(exc).__name__}: {exc}".split())[:200]
        return f"did not answer as a Dask scheduler ({why})"
    return None


def check_scheduler(address: str, *, timeout: float | None = None) -> str:
    """Check that ``address`` is a Dask scheduler that answers; return it as Dask wants it.

    The protocol must be one of :data:`SCHEDULER_SCHEMES` and a port given. A refused
    connection fails at once; an unresolvable or unreachable host, or a port that accepts but
    does not speak Dask, fails after at most ``timeout`` s (default ``SCHEDULER_TIMEOUT_S``)
    for the connection and as much for Dask's greeting.

    Raises
    ------
    InvalidArgument
        ``scheduler: ...`` naming the address and what went wrong.

    Examples
    --------
    >>> check_scheduler("garbage://x")
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: scheduler: unknown protocol 'garbage' in 'garbage://x'; \
expected tcp://, tls://, ws://, wss:// followed by HOST:PORT
    """
    timeout = SCHEDULER_TIMEOUT_S if timeout is None else timeout
    full, host, port = _split_address(address)
    why = _tcp_reachable(host, port, timeout)
    if why is None:
        why = _dask_handshake(full, timeout)
    if why is not None:
        raise InvalidArgument(f"scheduler {address!r}: {why}")
    return full


def start_client(*, scheduler: str | None, workers: int | None):
    """A ``distributed.Client``: on ``scheduler`` if given, else on a new LocalCluster.

    The LocalCluster has one process per core (or ``workers``) and one thread per worker:
    claims are CPU-bound Python, and one thread per process avoids the GIL and keeps codac's
    per-thread rounding mode simple. A scheduler address goes through
    :func:`check_scheduler` first. Returns ``(client, cluster_or_None)``.
    """
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        address = check_scheduler(scheduler)
        try:
            return Client(address, timeout=SCHEDULER_TIMEOUT_S), None
        except (OSError, TimeoutError) as exc:  # it answered the probe, then went away
            raise InvalidArgument(f"scheduler {scheduler!r}: {type(exc).__name__}: "
                                  f"{exc}") from None
    n = workers or usable_cores()
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.ERROR)
    return Client(cluster), cluster


@contextlib.contextmanager
def _sweep_progress():
    """A ``progress(done, total)`` callback for the sweep, shown by :mod:`apfcheck.progress`.

    Points found in the cache at the start are left out of the counts (and named in the line),
    so the rate and ETA are those of the points being computed.
    """
    from apfcheck.progress import progress_reporter

    cached: list[int] = []
    with progress_reporter("sweep", None, unit="points") as update:
        def progress(done: int, total: int) -> None:
            if not cached:
                cached.append(done)
            info = f"{cached[0]} more from the cache" if cached[0] else ""
            update(done - cached[0], total=total - cached[0], info=info)

        yield progress


_REFUSAL_WORDS = {"damaged": "edited or damaged", "other-code": "from other apfcheck code",
                  "schema": "outside the schema"}


def sweep_command(
    scenario: Annotated[str, typer.Option(
        "--scenario", "-s", metavar="NAME|FILE", help="Base scenario: preset or TOML file."
    )],
    param: Annotated[list[str], typer.Option(
        "--param", metavar="NAME=LO:HI:N",
        help="Swept scenario key by dotted path (e.g. potential.k_rep=0.1:0.4:4); repeat.",
    )],
    out: Annotated[Path, typer.Option("--out", "-o", metavar="DIR",
                                      help="Output folder (table, cache, manifest).")],
    sample: Annotated[str, typer.Option(
        "--sample", metavar="grid|lhs:N|random:N", help="How points are drawn.")] = "grid",
    claims: Annotated[str | None, typer.Option(
        "--claims", metavar="ID,...", help="Claims to check at every point.")] = None,
    measure: Annotated[list[str] | None, typer.Option(
        "--measure", metavar="equilibria|simulate|basins",
        help="Measure at every point; repeat or comma-separate.")] = None,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", metavar="ADDRESS",
        help="Dask scheduler of an existing cluster (default: a LocalCluster).")] = None,
    workers: Annotated[int | None, typer.Option(
        "--workers", metavar="N", help="LocalCluster worker processes (default: cores).",
    )] = None,
    resume: Annotated[bool, typer.Option(
        "--resume", help="Reuse results cached in DIR; run only the missing points.")
    ] = False,
    profile: Annotated[str, typer.Option(
        "--profile", metavar="quick|ci|deep", help="Budget profile.")] = "quick",
    seed: Annotated[int, typer.Option(
        "--seed", metavar="N", help="Seed of lhs/random sampling.")] = 0,
    force: Annotated[bool, typer.Option(
        "--force", help="Allow more --workers than the machine has cores.")] = False,
) -> int:
    """Check claims or measure a scenario over a grid or sample of its numeric keys."""
    from apfcheck.fileio import check_out_dir
    from apfcheck.scenario import load_scenario
    from apfcheck.scenario.io import _to_document
    from apfcheck.settings import get_profile
    from apfcheck.sweep.evaluate import MEASURES, claims_by_id
    from apfcheck.sweep.params import parse_param, parse_sample, sample_points

    settings = get_profile(profile)
    check_workers(workers, force=force)
    if scheduler is not None and workers is not None:
        raise InvalidArgument("workers: --workers sizes a LocalCluster; with --scheduler "
                              "the cluster's own workers run the sweep")
    if scheduler is not None:
        _split_address(scheduler)  # a malformed address exits before anything loads
    if seed < 0:
        raise InvalidArgument(f"seed: expected an integer >= 0, got {seed}")
    base = load_scenario(scenario)
    doc = _to_document(base)
    ranges = [parse_param(p, doc) for p in param]
    how = parse_sample(sample)
    points = sample_points(ranges, how, seed=seed)
    items: list[str] = []
    if claims:
        known = claims_by_id()
        for cid in (c.strip() for c in claims.split(",")):
            if cid not in known:
                raise InvalidArgument(f"claims: unknown claim id {cid!r}")
            items.append(f"claim:{cid}")
    for m in (x.strip() for spec in (measure or []) for x in spec.split(",")):
        if m not in MEASURES:
            raise InvalidArgument(f"measure: expected one of {', '.join(MEASURES)}, "
                                  f"got {m!r}")
        items.append(f"measure:{m}")
    if not items:
        raise InvalidArgument("claims: give --claims ID,... and/or --measure NAME")
    items = list(dict.fromkeys(items))
    check_out_dir(out)

    from apfcheck.sweep.run import run_sweep

    client, cluster = start_client(scheduler=scheduler, workers=workers)
    try:
        with _sweep_progress() as update:
            result = run_sweep(doc, ranges, points, items, out, client=client,
                               settings=settings, resume=resume, sample=how, seed=seed,
                               base_name=base.name, progress=update)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    refused = ""
    if resume:
        n = sum(result.refused.values())
        why = ", ".join(f"{k} {_REFUSAL_WORDS[r]}" for r, k in result.refused.items())
        refused = (f", {n} cache {'entry' if n == 1 else 'entries'} refused and recomputed"
                   + (f" ({why})" if why else ""))
    print(f"sweep: {result.total} points, {result.computed} computed, {result.cached} "
          f"from cache, {result.invalid} invalid{refused}; wrote {result.table}")
    return 0


def region_command(
    scenario: Annotated[str, typer.Option(
        "--scenario", "-s", metavar="NAME|FILE", help="Base scenario: preset or TOML file."
    )],
    param: Annotated[list[str], typer.Option(
        "--param", metavar="NAME=LO:HI",
        help="Potential parameter as an interval (k_rep, rho0 or k_att; kappa for the "
        "navigation function); once or twice.",
    )],
    out: Annotated[Path, typer.Option("--out", "-o", metavar="FILE.json",
                                      help="Paving JSON file.")],
    depth: Annotated[int, typer.Option("--depth", metavar="D",
                                       help="Splits per parameter axis at most.")] = 4,
    goal: Annotated[list[str] | None, typer.Option(
        "--goal", metavar="fire:K|dock", help="Goal; repeat. Default: every goal.")] = None,
    no_refute: Annotated[bool, typer.Option(
        "--no-refute", help="Do not look for counterexamples in unproved boxes.")] = False,
    profile: Annotated[str, typer.Option(
        "--profile", metavar="quick|ci|deep", help="Budget profile of refutations.")
    ] = "quick",
) -> int:
    """Certify boxes of potential parameters: no false minimum for any parameter in a box.

    The scenario's own potential (any family) is certified, with the parameters as
    interval inputs of the same compiled model the equilibria enumeration uses.
    """
    import json

    from apfcheck.equilibria import resolve_goal
    from apfcheck.fileio import write_atomic
    from apfcheck.scenario import load_scenario
    from apfcheck.settings import get_profile
    from apfcheck.sweep.region import REGION_PARAMS, pave

    settings = get_profile(profile)
    domain: dict[str, tuple[float, float]] = {}
    for p in param:
        name, sep, spec = p.partition("=")
        name = name.strip().removeprefix("potential.")
        if not sep or name not in REGION_PARAMS:
            raise InvalidArgument(f"param: expected NAME=LO:HI with NAME one of "
                                  f"{', '.join(REGION_PARAMS)}, got {p!r}")
        try:
            lo, hi = (float(v) for v in spec.split(":"))
        except ValueError:
            raise InvalidArgument(f"param {name}: expected LO:HI, got {spec!r}") from None
        if not (0 < lo < hi and hi < float("inf")):
            raise InvalidArgument(f"param {name}: expected 0 < LO < HI, got {spec!r}")
        domain[name] = (lo, hi)
    if not 1 <= len(domain) <= 2:
        raise InvalidArgument("param: give one or two distinct --param NAME=LO:HI")
    if not 0 <= depth <= 12:
        raise InvalidArgument(f"depth: expected 0..12, got {depth}")
    from apfcheck.fileio import check_out_file

    check_out_file(out, option="out")
    base = load_scenario(scenario)
    for g in goal or ():
        resolve_goal(base, g)
    paving = pave(base, domain, depth=depth, goals=goal or None, settings=settings,
                  refute=not no_refute)
    write_atomic(out, (json.dumps(paving.to_json_dict(), indent=1) + "\n").encode())
    fr = paving.to_json_dict()["fractions"]
    print(f"region: {len(paving.boxes)} boxes; proved {fr['proved']:.1%}, refuted "
          f"{fr['refuted']:.1%}, undecided {fr['undecided']:.1%}; wrote {out}")
    return 0


def where_command(
    out: Annotated[Path, typer.Option("--out", "-o", metavar="DIR",
                                      help="Folder for where-it-holds.md/.html/.svg.")],
    sweep: Annotated[list[Path] | None, typer.Option(
        "--sweep", metavar="DIR", help="A sweep output folder; repeat.")] = None,
    column: Annotated[list[str] | None, typer.Option(
        "--column", metavar="COL",
        help="Status column per --sweep (default: the first *.status or "
        "equilibria.no_false_minimum column).")] = None,
    paving: Annotated[list[Path] | None, typer.Option(
        "--paving", metavar="FILE.json", help="A paving from apfcheck region; repeat.")
    ] = None,
) -> int:
    """Render the "where it holds" section (Markdown + HTML) from sweeps and pavings."""
    from apfcheck.fileio import write_atomic
    from apfcheck.report.html import where_page
    from apfcheck.report.markdown import markdown_section
    from apfcheck.report.where import svg
    from apfcheck.sweep.where import load_paving, load_sweep

    if not sweep and not paving:
        raise InvalidArgument("where: give --sweep DIR and/or --paving FILE")
    from apfcheck.fileio import check_out_dir

    check_out_dir(out)
    items = [load_sweep(d, column=column[k] if column and k < len(column) else None)
             for k, d in enumerate(sweep or ())]
    items += [load_paving(f) for f in paving or ()]
    out.mkdir(parents=True, exist_ok=True)
    figs = []
    for i, d in enumerate(items):
        name = f"where-{i + 1}.svg"
        write_atomic(out / name, svg(d).encode("utf-8"))
        figs.append((d, name))
    write_atomic(out / "where-it-holds.md", markdown_section(figs).encode("utf-8"))
    write_atomic(out / "where-it-holds.html", where_page(items).encode("utf-8"))
    print(f"where: {len(items)} diagrams; wrote {out / 'where-it-holds.md'} and .html")
    return 0


def register(app: typer.Typer) -> None:
    """Add ``sweep``, ``region`` and ``where`` to the apfcheck command line."""
    app.command("sweep")(sweep_command)
    app.command("region")(region_command)
    app.command("where")(where_command)
