"""Falsification campaigns: one Hypothesis search per Dask task, each with its own seed.

Task ``k`` of a campaign with base seed ``S`` runs :func:`apfcheck.falsify.search.falsify` with
seed ``S + k`` and its share of the examples, so the tasks draw from disjoint random streams.
The winner is the counterexample with the most negative monitor margin (the strongest
violation; ties go to the lowest seed). Each task's seed and example budget are recorded, so
``apfcheck falsify --seed S+k --examples E`` replays the winning search on one machine.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["CampaignResult", "campaign_task", "falsify_campaign_cli", "run_campaign"]


@dataclass(frozen=True)
class CampaignResult:
    """Per-task outcomes (``seed``, ``examples``, ``found``, ``margin``) and the winner."""

    property: str
    base: str
    tasks: tuple[dict[str, Any], ...]
    best: Any  # the winning FalsifyResult, or None

    @property
    def found(self) -> bool:
        return self.best is not None

    def to_json_dict(self) -> dict[str, Any]:
        win = None
        if self.best is not None:
            win = {"seed": self.best.seed, "examples": self.best.examples,
                   "margin": self.best.counterexample.monitor.margin}
        return {"property": self.property, "base": self.base, "tasks": list(self.tasks),
                "winner": win}


def campaign_task(property: str, base_toml: str, seed: int, examples: int,
                  steps: int | None, vary: Sequence[str], engine: str | None = None):
    """One worker's search (runs on a Dask worker)."""
    from apfcheck.falsify.search import falsify
    from apfcheck.scenario import loads_scenario

    return falsify(property, loads_scenario(base_toml), max_examples=examples, seed=seed,
                   steps=steps, vary=tuple(vary), engine=engine)


def run_campaign(property: str, base, *, client, tasks: int, examples: int, seed: int = 0,
                 steps: int | None = None, vary: Sequence[str] = ("starts", "battery"),
                 engine: str | None = None) -> CampaignResult:
    """Spread ``examples`` over ``tasks`` searches with seeds ``seed .. seed + tasks - 1``."""
    from distributed import wait

    from apfcheck.scenario import dumps_scenario

    text = dumps_scenario(base)
    share = max(1, math.ceil(examples / tasks))
    futures = [client.submit(campaign_task, property, text, seed + k, share, steps,
                             tuple(vary), engine, pure=False) for k in range(tasks)]
    wait(futures)
    results = [f.result() for f in futures]
    rows = []
    best = None
    for r in results:
        margin = r.counterexample.monitor.margin if r.found else None
        rows.append({"seed": r.seed, "examples": r.examples, "found": r.found,
                     "margin": margin})
        if r.found and (best is None
                        or margin < best.counterexample.monitor.margin):
            best = r
    return CampaignResult(property, base.name, tuple(rows), best)


def falsify_campaign_cli(property: str, base, *, workers: int | None, scheduler: str | None,
                         examples: int, seed: int, steps: int | None, vary: Sequence[str],
                         out, engine: str | None = None):
    """``apfcheck falsify --workers/--scheduler``: run the campaign, record its seeds in
    ``out/campaign-<property>.json``, return the winning FalsifyResult (or the lowest seed's
    empty result when none found a counterexample)."""
    import json
    from pathlib import Path

    from apfcheck.errors import InvalidArgument
    from apfcheck.fileio import write_atomic
    from apfcheck.sweep.commands import start_client

    if workers is not None and workers < 1:
        raise InvalidArgument(f"--workers: expected an integer >= 1, got {workers}")
    client, cluster = start_client(scheduler=scheduler, workers=workers)
    try:
        n = workers or max(1, len(client.scheduler_info().get("workers", {})))
        result = run_campaign(property, base, client=client, tasks=n, examples=examples,
                              seed=seed, steps=steps, vary=vary, engine=engine)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / f"campaign-{property}.json",
                 (json.dumps(result.to_json_dict(), indent=1) + "\n").encode("utf-8"))
    print(f"campaign: {len(result.tasks)} searches, seeds {seed}..{seed + len(result.tasks) - 1}; "
          f"wrote {out / f'campaign-{property}.json'}")
    if result.best is not None:
        return result.best
    from apfcheck.falsify.search import FalsifyResult

    return FalsifyResult(property, base.name, examples, seed, tuple(vary), None)
