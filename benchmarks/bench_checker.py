"""Certificates of the presets' critical-point listings, checked by the stand-alone checker.

For every goal of both presets: the engine's listing, its certificate (or the reason there is
none), and the time ``python -I -S apfcheck/checker.py`` takes on it, as a whole process on one
core, against the engine's own enumeration of the same goal timed in this run (the baseline:
what re-running apfcheck would cost, its first call with compilation included). Then 1,000
mutants of the ``paper`` dock certificate (:mod:`apfcheck.certificates.mutate`) must all be
rejected.

Last line: one JSON object with certificates, goals, checker_s_total (CPU seconds of the
checker processes), engine_s_total, checker_lines (lines of code: no blank, comment or
docstring line) and checker_file_lines, mutants, mutants_rejected, sos_blocks_max and
undecided_boxes_before / undecided_boxes_after. There are no SOS certificates yet, so
sos_blocks_max is null and the undecided counts are the engine's (the two are equal).
"""

from __future__ import annotations

import argparse
import ast
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from apfcheck import checker
from apfcheck.certificates import critical_points_certificate
from apfcheck.certificates.mutate import trial
from apfcheck.equilibria import find_critical_points, resolve_goal
from apfcheck.scenario import load_scenario

CHECKER = Path(checker.__file__)


def _code_lines(path: Path) -> int:
    text = path.read_text(encoding="utf-8")
    docs = set()
    for node in ast.walk(ast.parse(text)):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(getattr(body[0], "value", None), ast.Constant) \
                and isinstance(body[0].value.value, str):
            docs.update(range(body[0].lineno, body[0].end_lineno + 1))
    return sum(1 for i, line in enumerate(text.splitlines(), 1)
               if line.strip() and not line.strip().startswith("#") and i not in docs)


def _checker_cpu(cert: Path, scenario: Path) -> tuple[float, str]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run([sys.executable, "-I", "-S", str(CHECKER), str(cert), str(scenario)],
                          capture_output=True, text=True, check=False)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, (proc.stdout or proc.stderr).strip()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mutants", type=int, default=1000)
    args = parser.parse_args()
    rows, checker_s, engine_s, undecided = [], 0.0, 0.0, 0
    mutated = None
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("paper", "paper-code"):
            s = load_scenario(name)
            for goal in ["dock", *(f"fire:{k + 1}" for k in range(len(s.fires)))]:
                point = resolve_goal(s, goal)
                # The first call, compilation included: what re-running apfcheck costs.
                t = time.process_time()
                report = find_critical_points(s, point, revalidate=False)
                engine = time.process_time() - t
                engine_s += engine
                undecided += len(report.undecided)
                cert = critical_points_certificate(s, goal, report)
                if not cert.written:
                    rows.append((name, goal, engine, None, f"none: {cert.reason}"))
                    continue
                doc = Path(tmp) / f"{name}-{goal.replace(':', '')}.json"
                toml = doc.with_suffix(".toml")
                doc.write_text(json.dumps(cert.document), encoding="utf-8")
                toml.write_text(cert.scenario_toml, encoding="utf-8")
                cpu, verdict = _checker_cpu(doc, toml)
                checker_s += cpu
                rows.append((name, goal, engine, cpu, verdict))
                if (name, goal) == ("paper", "dock"):
                    mutated = trial(cert.document, cert.scenario_toml.encode(),
                                    mutants=args.mutants, seed=20261222)
    print(f"{'scenario':<11} {'goal':<7} {'engine s':>9} {'checker s':>10}  verdict")
    for name, goal, engine, cpu, verdict in rows:
        shown = "-" if cpu is None else f"{cpu:.2f}"
        print(f"{name:<11} {goal:<7} {engine:9.2f} {shown:>10}  {verdict[:90]}")
    written = sum(1 for r in rows if r[3] is not None)
    valid = sum(1 for r in rows if r[3] is not None and r[4].startswith("valid"))
    print(f"{written} certificates for {len(rows)} goals, {valid} valid; checker "
          f"{checker_s:.1f} s CPU in all (target <= 120 s), engine {engine_s:.1f} s")
    if mutated is not None:
        print(f"mutants: {mutated.rejected}/{mutated.mutants} rejected, by kind "
              f"{mutated.by_kind}")
    lines = _code_lines(CHECKER)
    print(f"checker: {lines} lines of code (target <= 800), "
          f"{len(CHECKER.read_text(encoding='utf-8').splitlines())} in the file")
    print(json.dumps({
        "certificates": written, "certificates_valid": valid, "goals": len(rows),
        "checker_s_total": round(checker_s, 2), "engine_s_total": round(engine_s, 2),
        "checker_lines": lines,
        "checker_file_lines": len(CHECKER.read_text(encoding="utf-8").splitlines()),
        "mutants": None if mutated is None else mutated.mutants,
        "mutants_rejected": None if mutated is None else mutated.rejected,
        "sos_blocks_max": None,
        "undecided_boxes_before": undecided, "undecided_boxes_after": undecided,
    }))


if __name__ == "__main__":
    main()
