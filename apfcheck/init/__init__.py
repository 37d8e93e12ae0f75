"""``apfcheck init DIR``: scaffold an audit project for your own controller.

It writes a scenario (``scenario.toml``, with a choice of potential family and a Lyapunov
candidate), a ``proofs/`` folder with one claim, and a README saying how to run the audit.
Everything is written into a temporary folder and renamed into place at the end, so a
failure never leaves a half-written project. It computes nothing.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from apfcheck.errors import InvalidArgument
from apfcheck.fileio import STORAGE_ERRNOS, storage_errors

__all__ = ["FILES", "scaffold"]

SCENARIO = '''\
# A scenario for your controller. Every key is documented in apfcheck's docs/scenario.md;
# `apfcheck scenario show paper` prints the paper's preset with every key spelled out.
name = "my-controller"
description = "my APF controller: quadratic attraction, Ge-Cui goal-aware repulsion"

[arena]
bounds = [-1.0, 1.0, -1.0, 1.0]

[potential]
k_att = 1.0
k_rep = 0.02
rho0 = 0.15
# attractive = "quadratic" | "conic" | "quadratic-conic" (+ switch_distance)
# repulsive  = "khatib" | "ge-cui" (+ n) | "exponential" (+ gain, length)
#            | "navigation-function" (+ kappa) | "expression" (+ expression)
repulsive = "ge-cui"
n = 2
# repulsive = "expression"
# expression = "piecewise(k_rep/2*(1/rho - 1/rho0)^2*d_goal^2, rho <= rho0, 0)"

[[trees]]
center = [0.3, 0.2]
[[trees]]
center = [-0.4, 0.5]
[[trees]]
center = [0.0, -0.3]

[[fires]]
center = [-0.8, 0.6]
[[fires]]
center = [0.8, 0.1]

[dock]
center = [0.9, -0.9]

[robots]
count = 3
battery = [95, 90, 60]
dynamics = "single_integrator"

[sim]
steps = 600

# A Lyapunov candidate to certify along the closed loop (claim lyapunov.decrease). Variables:
# x, y (and theta for the unicycle), the goal gx, gy, and U, the potential.
[[lyapunov]]
id = "V-near-dock"
expression = "U"
dynamics = "single-integrator"
region = [0.6, 1.0, -1.0, -0.6]
'''

CLAIM = '''\
"""My own claim about my controller (collected like a pytest test: nothing runs at import)."""

import sympy as sp

from apfcheck.claims import RecheckResult, Verdict, Witness, claim
from apfcheck.potential import PotentialModel, exact
from apfcheck.potential.reference import reference_gradient


@claim(id="mine.dock-is-critical", source="my design notes",
       statement="A robot sent to the dock feels no force once it is there: grad U = 0.")
def check_dock_is_critical(ctx):
    model = PotentialModel.from_scenario(ctx.scenario)
    dock = tuple(exact(v) for v in ctx.scenario.dock.center)
    grad = [sp.radsimp(g) for g in model.gradient_at(dock, goal=dock)]  # exact SymPy numbers
    if all(g == 0 for g in grad):
        return Verdict.proved("grad U = 0 exactly at the dock")

    def recheck(w):
        gx, gy = reference_gradient(ctx.scenario, ctx.scenario.dock.center,
                                    ctx.scenario.dock.center)
        return RecheckResult(bool(abs(gx) + abs(gy) > 1e-12), "mpmath reference potential",
                             f"grad U = ({gx}, {gy})")

    return Verdict.refuted(
        f"grad U = {[float(g) for g in grad]} at the dock",
        Witness("state", {"variables": {"grad_U": [str(g) for g in grad]}}, recheck=recheck))
'''

README = '''\
# My controller audit

Scaffolded by `apfcheck init`. Check the scenario, then run the audit:

    apfcheck scenario check scenario.toml
    apfcheck verify --scenario scenario.toml --out report
    apfcheck verify --scenario scenario.toml --claims proofs --out report-mine

The first `verify` runs every claim that ships with apfcheck whose needs your scenario meets
(the others say n/a and name the missing need); the second runs only your own claims in
`proofs/`. Reports land in `report*/report.{md,html,json}`.

Edit `scenario.toml` to describe your controller: the potential family, the obstacles, the
robots and their dynamics, and the Lyapunov candidates you want certified.
'''

FILES = {"scenario.toml": SCENARIO, "proofs/claim_mine.py": CLAIM, "README.md": README}


def scaffold(directory: str | os.PathLike) -> tuple[Path, ...]:
    """Create the audit project in ``directory`` (which must not exist, or be empty).

    A new folder is written beside its final place and renamed into it, so it appears whole
    or not at all.  An existing empty folder (or a symlink to one) is kept, with its owner,
    mode and any mount on it: the files are written into a hidden folder inside it and moved
    up; if that fails, what was moved is taken out again.

    Returns the paths written, spelled through ``directory`` as given.

    Raises
    ------
    InvalidArgument
        If ``directory`` exists and is not an empty folder, is a dangling symlink, its parent
        does not exist or cannot be written.
    OutputError
        If the machine refuses a write (disk full); nothing is left behind.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> root = pathlib.Path(tempfile.mkdtemp())
    >>> sorted(p.name for p in scaffold(root / "audit"))
    ['README.md', 'claim_mine.py', 'scenario.toml']
    """
    target = Path(directory)
    if target.is_symlink() and not target.exists():
        raise InvalidArgument(f"init: {str(target)!r} is a dangling symlink (to "
                              f"{os.readlink(target)!r}); give a folder to create")
    if target.exists() and (not target.is_dir() or any(target.iterdir())):
        raise InvalidArgument(f"init: {str(target)!r} exists and is not an empty folder")
    with storage_errors(target, option="init", consequence="nothing was written"):
        if target.exists():
            _fill_empty_folder(target)
        else:
            _create_folder(target)
    return tuple(target / rel for rel in FILES)


def _write_project(root: Path) -> None:
    for rel, text in FILES.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")


def _staging_folder(parent: Path, name: str) -> Path:
    try:
        return Path(tempfile.mkdtemp(dir=parent, prefix=f".{name}.", suffix=".tmp"))
    except OSError as exc:
        if exc.errno in STORAGE_ERRNOS:
            raise
        raise InvalidArgument(f"init: cannot create a folder in {str(parent)!r} "
                              f"({os.strerror(exc.errno or 0).lower()})") from None


def _create_folder(target: Path) -> None:
    parent = target.absolute().parent
    if not parent.is_dir():
        raise InvalidArgument(f"init: parent folder does not exist: {str(parent)!r}")
    tmp = _staging_folder(parent, target.name)
    try:
        _write_project(tmp)
        os.rename(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _fill_empty_folder(target: Path) -> None:
    # Works through a symlink and for "." alike: the folder itself is never replaced.
    tmp = _staging_folder(target, "apfcheck-init")
    moved: list[Path] = []
    try:
        _write_project(tmp)
        for entry in sorted({rel.split("/")[0] for rel in FILES}):
            destination = target / entry
            if destination.exists() or destination.is_symlink():  # appeared meanwhile
                raise InvalidArgument(f"init: {str(target)!r} is no longer empty")
            os.rename(tmp / entry, destination)
            moved.append(destination)
        tmp.rmdir()
    except BaseException:
        for path in moved:
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path, ignore_errors=True)
            else:
                path.unlink(missing_ok=True)
        shutil.rmtree(tmp, ignore_errors=True)
        raise
