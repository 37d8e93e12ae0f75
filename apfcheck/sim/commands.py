"""``apfcheck simulate`` and ``apfcheck monitor``: run or score one scenario, print a short
summary, write JSON (and a plot).

Thin: validates options, calls :func:`apfcheck.sim.simulate` or
:func:`apfcheck.sim.recorded.score_trajectory`, writes files atomically after all validation.
Bad input raises InvalidScenario / InvalidArgument / InvalidTrace (exit 4 in ``cli.run``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from apfcheck.errors import InvalidArgument
from apfcheck.fileio import write_atomic
from apfcheck.textsafe import terminal_safe

__all__ = ["SHOWN_EVENTS", "SHOWN_ROBOTS", "monitor_document", "monitor_lines", "register",
           "summary_lines", "write_atomic"]

#: Robots listed one by one in the text summary; the rest are aggregated in one line.
SHOWN_ROBOTS = 8
#: Events listed one by one in ``apfcheck monitor``'s text output (the JSON has them all).
SHOWN_EVENTS = 40
#: The scenario keys that decide how ``apfcheck monitor`` scores a trajectory, shown with it.
SCORING_KEYS = ("sim.allocation", "fire.burn", "fire.pause_when_any_low", "sim.zone_test",
                "energy.recharge_order")


def _check_out(path: Path | None, option: str, suffixes: tuple[str, ...] = ()) -> None:
    if path is None:
        return
    if path.is_dir():
        raise InvalidArgument(f"{option}: is a folder, expected a file path, got {str(path)!r}")
    if not path.parent.is_dir():
        raise InvalidArgument(f"{option}: folder does not exist, got {str(path)!r}")
    if suffixes and path.suffix.lower() not in suffixes:
        raise InvalidArgument(f"{option}: expected a {'/'.join(suffixes)} file, got {str(path)!r}")


def register(app: typer.Typer) -> None:
    """Add ``simulate`` to the apfcheck command line."""

    @app.command("simulate")
    def simulate_command(
        scenario: Annotated[str, typer.Option("--scenario", "-s", metavar="NAME|FILE",
                                              help="Preset name or scenario TOML file.")],
        steps: Annotated[int | None, typer.Option("--steps", help="Main-loop steps "
                                                  "(default: sim.steps).")] = None,
        seed: Annotated[int | None, typer.Option("--seed", help="Override sim.seed (re-draws "
                                                 "sampled starts).")] = None,
        filter: Annotated[str | None, typer.Option(
            "--filter", metavar="none|robotarium|cbf",
            help="Safety filter (default: sim.filter).")] = None,
        engine: Annotated[str | None, typer.Option(
            "--engine", metavar="apfcheck|robotarium",
            help="Who moves the robots (default: sim.engine); robotarium needs the "
                 "[robotarium] extra.")] = None,
        json_out: Annotated[Path | None, typer.Option("--json", metavar="FILE",
                                                      help="Write the JSON summary.")] = None,
        plot: Annotated[Path | None, typer.Option("--plot", metavar="FILE",
                                                  help="Draw the trajectories (png/svg/pdf).")
                        ] = None,
        force: Annotated[bool, typer.Option(
            "--force", help="Run even when robots x steps is over the memory or time budget "
            "(docs/limits.md).")] = False,
    ) -> None:
        """Simulate a scenario and summarise fires, batteries, distances and violations."""
        from apfcheck.fileio import check_out_file

        # Where the output goes is checked before anything is loaded or computed.
        _check_out(json_out, "--json")
        _check_out(plot, "--plot", (".png", ".svg", ".pdf"))
        for path, option in ((json_out, "--json"), (plot, "--plot")):
            if path is not None:
                check_out_file(path, option=option)

        from apfcheck.progress import progress_reporter
        from apfcheck.scenario import dumps_scenario, load_scenario
        from apfcheck.sim import simulate
        from apfcheck.sim.loop import with_overrides
        from apfcheck.sim.monitors import run_monitors

        s = with_overrides(load_scenario(scenario), steps=steps, seed=seed, filter=filter,
                           engine=engine)
        total = s.sim.startup_steps + s.sim.steps
        with progress_reporter(f"simulate {s.name}", total, unit="steps") as update:
            result = simulate(s, record=plot is not None, force=force,
                              progress=lambda done, _: update(done))
            update(result.steps_run, total=result.steps_run)
        summary = result.summary()
        summary["monitors"] = {k: m.to_json() for k, m in run_monitors(result).items()}
        summary["scenario_toml"] = dumps_scenario(s)
        if json_out is not None:
            write_atomic(json_out, (json.dumps(summary, indent=2, allow_nan=False) + "\n")
                         .encode("utf-8"))
        if plot is not None:
            import io

            buf = io.BytesIO()
            # The legend sits outside the axes; "tight" keeps all of it in the file.
            result.plot(None).savefig(buf, format=plot.suffix.lower().lstrip("."),
                                      bbox_inches="tight")
            write_atomic(plot, buf.getvalue())
        for line in summary_lines(summary, s):
            typer.echo(line)

    @app.command("monitor")
    def monitor_command(
        scenario: Annotated[str, typer.Option("--scenario", "-s", metavar="NAME|FILE",
                                              help="Preset name or scenario TOML file.")],
        trace: Annotated[Path, typer.Option(
            "--trace", "-t", metavar="FILE",
            help="Recorded poses per step: .npz, .csv or .parquet (docs/monitor.md).")],
        startup_steps: Annotated[int, typer.Option(
            "--startup-steps", metavar="N",
            help="The first N recorded steps are the scenario's start-up phase (no battery "
                 "drawn, no fire burns). Default 0: the trace is the main loop.")] = 0,
        json_out: Annotated[Path | None, typer.Option("--json", metavar="FILE",
                                                      help="Write the JSON document.")] = None,
    ) -> None:
        """Score a recorded run (npz, CSV, Parquet poses) with a scenario's rules and monitors."""
        from apfcheck.fileio import check_out_file

        _check_out(json_out, "--json")
        if json_out is not None:
            check_out_file(json_out, option="--json")
        if startup_steps < 0:
            raise InvalidArgument(f"--startup-steps: expected an integer >= 0, got "
                                  f"{startup_steps}")

        from apfcheck.scenario import load_scenario
        from apfcheck.sim.monitors import run_monitors
        from apfcheck.sim.recorded import read_trajectory, score_trajectory

        s = load_scenario(scenario)
        tr = read_trajectory(trace)
        result = score_trajectory(s, tr, startup_steps=startup_steps)
        doc = monitor_document(result, run_monitors(result), scenario=s, trajectory=tr,
                               startup_steps=startup_steps)
        if json_out is not None:
            write_atomic(json_out, (json.dumps(doc, indent=2, allow_nan=False) + "\n")
                         .encode("utf-8"))
        for line in monitor_lines(doc):
            typer.echo(line)


def summary_lines(summary: dict, scenario) -> list[str]:
    """The text summary of a run: a few robots one by one, then one aggregate line.

    Robots that start below ``energy.low_threshold`` (no crossing is ever logged for them)
    and robots that run flat are flagged, whatever their position in the team.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.sim import simulate
    >>> s = load_scenario("paper")
    >>> lines = summary_lines(simulate(s, steps=10, record=False).summary(), s)
    >>> lines[2]
    '  robot 1: min battery 94.750, low at [], recharged at []'
    """
    low = scenario.energy.low_threshold
    robots = summary["robots"]
    depleted: dict[int, int] = {}
    for e in summary.get("depleted", []):
        depleted.setdefault(e["robots"][0], e["step"])
    starts_low = {i for i, b in enumerate(scenario.robots.battery) if b < low}
    lines = [f"{terminal_safe(scenario.name)}: {summary['steps_run']} steps "
             f"(start-up {summary['startup_steps']}), filter {summary['filter']}, "
             f"engine {summary.get('engine', 'apfcheck')}; "
             "robots and fires are numbered from 1 here, from 0 in the JSON"]
    order = [k + 1 for k in summary["fires_out_order"]]
    if scenario.fires:
        lines.append(f"  fires out at steps: {summary['fires_out_step']} (order {order})")
    else:
        lines.append("  fires: none in this scenario")
    flagged = sorted(starts_low | set(depleted))
    if flagged:
        parts = []
        for i in flagged[:SHOWN_ROBOTS]:
            why = []
            if i in starts_low:
                why.append(f"starts below the low threshold ({scenario.robots.battery[i]:g} "
                           f"< {low:g})")
            if i in depleted:
                why.append(f"DEPLETED at step {depleted[i]}")
            parts.append(f"robot {i + 1} " + " and ".join(why))
        more = len(flagged) - SHOWN_ROBOTS
        lines.append("  warning: " + "; ".join(parts) + (f"; and {more} more" if more > 0 else ""))
    shown = robots if len(robots) <= SHOWN_ROBOTS + 1 else robots[:SHOWN_ROBOTS]
    for i, r in enumerate(shown):
        note = ""
        if i in depleted:
            note = f", DEPLETED at step {depleted[i]}"
        elif i in starts_low:
            note = ", started low"
        lines.append(f"  robot {i + 1}: min battery {r['min_battery']:.3f}, low at "
                     f"{_steps(r['low_battery_steps'])}, recharged at "
                     f"{_steps(r['recharge_steps'])}{note}")
    rest = robots[len(shown):]
    if rest:
        k0 = len(shown)
        worst = min(range(len(rest)), key=lambda j: rest[j]["min_battery"])
        went_low = sum(1 for j, r in enumerate(rest)
                       if r["low_battery_steps"] or k0 + j in starts_low)
        recharged = sum(1 for r in rest if r["recharge_steps"])
        flat = sum(1 for j in range(len(rest)) if k0 + j in depleted)
        lines.append(f"  robots {k0 + 1}-{len(robots)} ({len(rest)} more): lowest battery "
                     f"{rest[worst]['min_battery']:.3f} (robot {k0 + worst + 1}), {went_low} went "
                     f"low, {recharged} recharged, {flat} depleted")
    lines.append(f"  min robot distance {summary['min_robot_distance']}, min tree distance "
                 f"{summary['min_tree_distance']}")
    lines.append(f"  collisions {len(summary['collisions'])}, boundary violations "
                 f"{len(summary['boundary_violations'])}, stuck {len(summary['stuck_robots'])}, "
                 f"non-finite force {len(summary['non_finite_forces'])}")
    return lines


def _steps(steps: list[int], limit: int = 6) -> str:
    """A step list, cut after ``limit`` entries (a long run can recharge hundreds of times)."""
    if len(steps) <= limit:
        return str(steps)
    return f"[{', '.join(map(str, steps[:limit]))}, ... {len(steps) - limit} more]"


def _dotted(scenario, key: str):
    node = scenario
    for part in key.split("."):
        node = getattr(node, part)
    return node


def monitor_document(result, monitors: dict, *, scenario, trajectory,
                     startup_steps: int) -> dict:
    """The JSON document of ``apfcheck monitor`` (docs/json.md): the rules that scored the
    trajectory, its events (``step``: the state index, ``iteration = step - 1``: the recorded
    step it happened in), fire-out steps and the monitors' margins.

    Examples
    --------
    >>> import numpy as np
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.sim.monitors import run_monitors
    >>> from apfcheck.sim.recorded import Trajectory, score_trajectory
    >>> s, still = load_scenario("paper"), np.zeros((4, 5, 3))
    >>> still[:, :, 0] = [-0.6, -0.3, 0.0, 0.3, 0.6]
    >>> tr = Trajectory(still)
    >>> r = score_trajectory(s, tr)
    >>> doc = monitor_document(r, run_monitors(r), scenario=s, trajectory=tr, startup_steps=0)
    >>> doc["steps"], doc["rules"]["fire.burn"], doc["monitors"]["battery"]["holds"]
    (3, 'every', True)
    """
    import apfcheck

    events = []
    for e in result.events:
        # A state check of the initial state happened in no recorded step.
        events.append({"step": e.step, "iteration": e.step - 1 if e.step > 0 else None,
                       **e.to_json()})
    return {
        "apfcheck_version": apfcheck.__version__,
        "scenario": scenario.name,
        "trace": trajectory.source,
        "robots": trajectory.robots,
        "steps": trajectory.steps,
        "startup_steps": startup_steps,
        "rules": {k: _dotted(scenario, k) for k in SCORING_KEYS},
        "events": events,
        "fires_out_step": list(result.fires_out_step),
        "final_battery": [float(x) for x in result.final_battery],
        "final_fire_intensity": [float(x) for x in result.final_intensity],
        "events_dropped": result.events_dropped,
        "monitors": {k: m.to_json() for k, m in monitors.items()},
    }


_EVENT_TEXT = {
    "fire_out": lambda e: f"fire {e['fire'] + 1} out ({e['robots_in_range']} robots in range)",
    "low_battery": lambda e: f"robot {e['robots'][0] + 1} battery below the low threshold "
                             f"({e['battery']:.3f})",
    "recharge": lambda e: f"robot {e['robots'][0] + 1} recharged at the dock (from "
                          f"{e['battery']:.3f})",
    "depleted": lambda e: f"robot {e['robots'][0] + 1} battery empty",
}


def _event_text(e: dict) -> str:
    text = _EVENT_TEXT.get(e["kind"])
    if text is not None:
        return text(e)
    who = " and ".join(f"robot {r + 1}" for r in e["robots"])
    return f"{e['kind'].replace('_', ' ')}: {who}" if who else e["kind"].replace("_", " ")


def monitor_lines(doc: dict) -> list[str]:
    """The text output of ``apfcheck monitor`` from its JSON document.

    Examples
    --------
    >>> doc = {"scenario": "s", "trace": "run.csv", "robots": 2, "steps": 9,
    ...        "startup_steps": 0, "rules": {"fire.burn": "every"},
    ...        "events": [{"step": 4, "iteration": 3, "kind": "fire_out", "robots": [],
    ...                    "fire": 0, "robots_in_range": 1}], "fires_out_step": [4],
    ...        "events_dropped": 0, "monitors": {"battery": {"name": "battery",
    ...        "holds": True, "margin": 24.5, "step": 9, "robots": [1]}}}
    >>> print("\\n".join(monitor_lines(doc)[2:]))
    events (step t: the state after t recorded steps; iteration t - 1: the step it happened in):
      step 4 (iteration 3): fire 1 out (1 robots in range)
    monitors (margin >= 0 holds; battery needs > 0):
      battery             holds     margin 24.5 at step 9 (robot 2)
    """
    lines = [f"{terminal_safe(doc['scenario'])}: trace {terminal_safe(doc['trace'])}, "
             f"{doc['steps']} steps of {doc['robots']} robots (start-up "
             f"{doc['startup_steps']}); robots and fires are numbered from 1 here, from 0 in "
             "the JSON",
             "  rules: " + ", ".join(f"{k} = {json.dumps(v)}" for k, v in doc["rules"].items()),
             "events (step t: the state after t recorded steps; iteration t - 1: the step it "
             "happened in):"]
    events = doc["events"]
    for e in events[:SHOWN_EVENTS]:
        it = "" if e["iteration"] is None else f" (iteration {e['iteration']})"
        lines.append(f"  step {e['step']}{it}: {_event_text(e)}")
    if len(events) > SHOWN_EVENTS:
        lines.append(f"  ... and {len(events) - SHOWN_EVENTS} more (all in the JSON)")
    if not events:
        lines.append("  none")
    if doc["events_dropped"]:
        lines.append(f"  warning: {doc['events_dropped']} events not kept (the log was full)")
    lines.append("monitors (margin >= 0 holds; battery needs > 0):")
    for name, m in doc["monitors"].items():
        margin = "inf" if m["margin"] is None else f"{m['margin']:.6g}"
        where = ""
        if m["step"] >= 0:
            who = ", ".join(str(r + 1) for r in m["robots"])
            noun = "robots" if len(m["robots"]) > 1 else "robot"
            where = f" at step {m['step']}" + (f" ({noun} {who})" if who else "")
        lines.append(f"  {name:<19} {'holds' if m['holds'] else 'VIOLATED':<9} "
                     f"margin {margin}{where}")
    return lines
