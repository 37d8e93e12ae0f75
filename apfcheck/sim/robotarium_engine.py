"""The robotarium engine: the Robotarium simulator (package ``rps``) moves the robots.

apfcheck's own engine integrates the motion in compiled kernels.  This one hands every step to
``rps.robotarium.Robotarium``, headless and unpaced, the way the published script drives it:

* start-up steps use rps's ``si_position_controller`` towards the start-up targets, then the
  barrier, the ``robots.max_speed`` clip and the barrier again; main-loop steps use apfcheck's
  controller (the kernels' nominal APF velocity, clipped), then the barrier once;
* ``filter = "robotarium"`` calls rps's own ``create_single_integrator_barrier_certificate``
  (its loose cvxopt solve, whose status rps never reports); ``"cbf"`` uses apfcheck's filter;
* velocities go through rps's ``si_to_uni_dyn`` and ``set_velocities``;
* rps's own checks (``_validate``: boundary, collision, actuator) become the ``boundary``,
  ``collision`` and ``wheel`` events, with ``detail["source"] = "rps"``.

Three differences of the PyPI package from the Robotarium the script ran on are handled here
without touching the installed package: its ``set_velocities`` limits ``|v| <= 0.2`` and
``|w| <= 3.64`` (the engine keeps the commanded velocities, as that version does); its ``step``
never converts the velocities to wheel speeds and back (the engine applies that round trip,
with rps's own conversion functions, after rps's checks, as that version's ``step`` does,
unless ``robots.wheel_round_trip = false``); and
it creates no axes without a figure (the engine never draws).  Battery, docking, fires,
allocation and every other monitor are the kernels' bookkeeping on the poses rps returns, so
results have the apfcheck engine's form.

The package is optional: ``pip install 'apfcheck[robotarium]'``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from apfcheck.errors import InvalidArgument
from apfcheck.numerics import row_norms
from apfcheck.scenario import Scenario
from apfcheck.sim.controller import apply_filter
from apfcheck.sim.result import Event
from apfcheck.sim.state import (
    ROBOTARIUM_GAMMA,
    ROBOTARIUM_SAFETY_RADIUS,
    STARTUP_GAIN,
    STARTUP_SPEED_LIMIT,
)

__all__ = ["EXTRA_HINT", "RobotariumStepper", "import_rps", "rps_available",
           "runs_on_robotarium"]

EXTRA_HINT = "pip install 'apfcheck[robotarium]'"


def rps_available() -> bool:
    """Whether the Robotarium simulator (``rps``) can be imported.

    Examples
    --------
    >>> isinstance(rps_available(), bool)
    True
    """
    try:
        import_rps()
    except InvalidArgument:
        return False
    return True


def import_rps() -> Any:
    """The ``rps`` modules the engine uses, as a namespace; a one-line error names the extra."""
    try:
        from rps import robotarium
        from rps.utilities import barrier_certificates, controllers, transformations
    except ImportError as exc:
        raise InvalidArgument(f"engine 'robotarium' needs the Robotarium simulator (package "
                              f"rps, {exc.name or 'rps'} not importable): {EXTRA_HINT}") from None
    return _Rps(robotarium, barrier_certificates, controllers, transformations)


@dataclass(frozen=True)
class _Rps:
    robotarium: Any
    barrier_certificates: Any
    controllers: Any
    transformations: Any


def check_supported(s: Scenario) -> None:
    """Raise InvalidArgument when rps cannot run ``s`` as written (fields it fixes itself)."""
    rob = s.robots
    if rob.dynamics != "unicycle":
        raise InvalidArgument(f"engine 'robotarium' moves unicycles: robots.dynamics must be "
                              f"'unicycle', got {rob.dynamics!r}")
    if not 1 <= rob.count <= 50:
        raise InvalidArgument(f"engine 'robotarium' runs 1 to 50 robots, got robots.count="
                              f"{rob.count}")


def runs_on_robotarium(s: Scenario) -> bool:
    """Whether the robotarium engine can run ``s`` here: rps is installed, the robots are
    unicycles and the time step and wheel geometry are the Robotarium's.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> runs_on_robotarium(load_scenario("paper"))  # point robots
    False
    """
    rob = s.robots
    return (rob.dynamics == "unicycle" and 1 <= rob.count <= 50 and s.sim.dt == 0.033
            and rob.wheel_radius == 0.016 and rob.base_length == 0.105
            and rob.max_wheel_speed == 12.5 and rps_available())


class RobotariumStepper:
    """One Robotarium instance and the script's velocity pipeline for one scenario.

    Parameters
    ----------
    scenario
        The scenario (its robots, filter and projection distance).
    poses
        ``(N, 3)`` initial ``[x, y, theta]``.
    targets
        ``(N, 2)`` start-up targets.
    """

    def __init__(self, scenario: Scenario, poses: np.ndarray, targets: np.ndarray) -> None:
        check_supported(scenario)
        rps = import_rps()
        rob = scenario.robots
        self.scenario = scenario
        self.n = rob.count
        self.filter = scenario.sim.filter
        self.max_speed = rob.max_speed
        self.round_trip = rob.wheel_round_trip
        self.robot = rps.robotarium.Robotarium(
            number_of_robots=self.n, show_figure=False, sim_in_real_time=False,
            initial_conditions=np.array(poses, dtype=float).T.copy())
        # rps fixes its own time step and wheel geometry; the scenario's must agree.
        for key, mine, theirs in (("sim.dt", scenario.sim.dt, self.robot.time_step),
                                  ("robots.wheel_radius", rob.wheel_radius,
                                   self.robot.wheel_radius),
                                  ("robots.base_length", rob.base_length,
                                   self.robot.base_length),
                                  ("robots.max_wheel_speed", rob.max_wheel_speed,
                                   self.robot.max_wheel_velocity)):
            if mine != theirs:
                raise InvalidArgument(f"engine 'robotarium' fixes {key} = {theirs!r} (the "
                                      f"Robotarium's), got {key}={mine!r}")
        self.cert = rps.barrier_certificates.create_single_integrator_barrier_certificate(
            barrier_gain=ROBOTARIUM_GAMMA, safety_radius=ROBOTARIUM_SAFETY_RADIUS)
        self.si_to_uni, self.uni_to_si = rps.transformations.create_si_to_uni_mapping(
            projection_distance=rob.projection_distance,
            angular_velocity_limit=rob.max_angular_speed)
        self.position_controller = rps.controllers.create_si_position_controller(
            x_velocity_gain=STARTUP_GAIN, y_velocity_gain=STARTUP_GAIN,
            velocity_magnitude_limit=STARTUP_SPEED_LIMIT)
        self.targets = np.array(targets, dtype=float).T.copy()
        self.ids = np.arange(self.n)
        self._onset: dict[tuple[str, tuple[int, ...]], bool] = {}

    # The script's velocity pipeline -------------------------------------------------------

    def _barrier(self, dxi: np.ndarray, xi: np.ndarray) -> tuple[np.ndarray, str | None]:
        if self.filter == "robotarium":
            return np.asarray(self.cert(dxi, xi), dtype=float), None
        out = apply_filter(self.filter, xi.T.copy(), dxi.T.copy(), self.scenario)
        return out.u.T.copy(), (out.status if out.status != "optimal" else None)

    def _clip(self, dxi: np.ndarray) -> np.ndarray:
        norms = row_norms(dxi.T)  # np.linalg.norm's bits, without its overflow
        over = norms > self.max_speed
        dxi[:, over] *= self.max_speed / norms[over]
        return dxi

    def command(self, u_nominal: np.ndarray, *, startup: bool) -> tuple[np.ndarray, str | None]:
        """Velocities ``(2, N)`` of the control points for this step, and a filter status
        other than optimal (apfcheck's ``cbf`` filter only; rps reports none)."""
        x = self.robot.get_poses()
        xi = self.uni_to_si(x)
        bad = None
        if startup:
            dxi = self.position_controller(xi, self.targets)
            if self.filter == "none":
                return self._clip(dxi), None
            dxi, bad = self._barrier(dxi, xi)
            dxi = self._clip(dxi)
            dxi, again = self._barrier(dxi, xi)
            return dxi, bad or again
        dxi = np.array(u_nominal, dtype=float).T.copy()
        if self.filter != "none":
            dxi, bad = self._barrier(dxi, xi)
        return dxi, bad

    def step(self, dxi: np.ndarray) -> dict[str, Any]:
        """Map ``dxi`` to unicycle commands, let rps check and step; rps's error counts."""
        r = self.robot
        dxu = self.si_to_uni(dxi, r.poses)
        # The PyPI set_velocities also limits |v| <= 0.2 and |w| <= 3.64, which the
        # Robotarium the script ran on does not; it checks and steps the commanded velocities.
        r.set_velocities(self.ids, dxu.copy())
        r.velocities = dxu
        errors = self.check()
        if self.round_trip:
            # The Robotarium the script was written for converts every step's velocities to
            # wheel speeds, caps them and converts back, after its checks; the PyPI step does
            # not (robots.wheel_round_trip = false runs it as it is).
            dxdd = r._uni_to_diff(r.velocities)
            over = np.absolute(dxdd) > r.max_wheel_velocity
            dxdd[over] = r.max_wheel_velocity * np.sign(dxdd[over])
            r.velocities = r._diff_to_uni(dxdd)
        r.step()
        return errors

    def check(self) -> dict[str, Any]:
        """rps's own validation of the current poses and velocities (a fresh error table:
        the PyPI ``_validate`` otherwise accumulates into one shared default dictionary)."""
        return self.robot._validate(errors={})

    @property
    def poses(self) -> np.ndarray:
        """Current ``(N, 3)`` poses."""
        return self.robot.poses.T

    # rps's errors as events ---------------------------------------------------------------

    def events(self, errors: dict[str, Any], t_state: int, t_step: int) -> list[Event]:
        """Onset events for rps's errors: boundary and collision of the state at ``t_state``,
        actuator of the step leading to ``t_step``.  rps counts; the robots are those its own
        predicates single out."""
        r = self.robot
        p = r.poses
        found: dict[tuple[str, tuple[int, ...]], Event] = {}
        if errors.get("boundary"):
            b = r.boundaries
            for i in range(self.n):
                x, y = p[0, i], p[1, i]
                if x < b[0] or x > b[0] + b[2] or y < b[1] or y > b[1] + b[3]:
                    found[("boundary", (i,))] = Event(t_state, "boundary", (i,),
                                                      {"source": "rps"})
        if errors.get("collision"):
            for i in range(self.n - 1):
                for j in range(i + 1, self.n):
                    d = float(np.linalg.norm(p[:2, i] - p[:2, j]))
                    if d <= r.robot_diameter:
                        found[("collision", (i, j))] = Event(
                            t_state, "collision", (i, j), {"distance": d, "source": "rps"})
        if errors.get("actuator"):
            dxdd = r._uni_to_diff(r.velocities)
            for i in np.flatnonzero(np.any(np.absolute(dxdd) > r.max_wheel_velocity, axis=0)):
                found[("wheel", (int(i),))] = Event(
                    t_step, "wheel", (int(i),),
                    {"wheel_speed": float(np.max(np.absolute(dxdd[:, i]))), "source": "rps"})
        out = []
        for key in set(self._onset) | set(found):
            now = key in found
            if now and not self._onset.get(key, False):
                out.append(found[key])
            self._onset[key] = now
        return sorted(out, key=lambda e: (e.step, e.kind, e.robots))
