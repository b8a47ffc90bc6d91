"""Robustness benchmark (issue 9): random requests a user would send, planned and classed.

**The generator** (:func:`requests`, seeded: ``numpy.random.default_rng(seed)``, one draw
sequence per request index so a request does not depend on how many came before):

- *Robot state.* At rest: the platform at a uniform point of the 4 m x 4 m square around
  the origin, heading uniform in (-pi, pi], arm yaw uniform in [-0.9, 0.9] rad, shoulder in
  [0.2, 1.0] rad, elbow in [-2.2, -0.6] rad (elbow up) with the forearm pointing away
  from the column (``cos(theta5 + theta6) >= 0.3``, else drawn again), all rates zero.
  In motion (every third request): a handover at a uniform time in [0.3, 0.8] T into a
  *running plan*, the general method's plan (searched by the paper's GA, fixed whatever
  the planner's own search) of an at-rest request drawn as above (a straight 1 to 3 m
  path in 4 to 6 s); the new request starts from that plan's ``q, qd, qdd`` there.
- *Path.* 1 to 6 waypoints (uniform), total length L uniform in [0.5, 6] m, measured
  along the polyline from the current end effector through the waypoints. The first
  waypoint is offset from the end effector by 0 to 0.5 m (uniform, random direction;
  with one waypoint it is the path's end, L away). The rest is a random walk of equal
  segments in the ground plane, the first one in a uniform direction, each next one
  turning by up to +-60 degrees, with the height moving by up to +-0.3 m per segment and
  kept in [0.6, 1.9] m. Duration: L / speed, speed uniform in [0.4, 1.0] m/s, at least
  ``MIN_DURATION`` (2 s). Timed (half of the requests): stamps by chord length (the first
  0), scaled so that with the join the planner prefixes the whole path takes about that
  duration; untimed: the request's duration is that. ``scenario_from_state`` joins the
  path to the end effector exactly as the planner node does.
- *Obstacles.* 0 to 3 (uniform) rectangles 0.3 to 1.2 m a side, turned uniformly, centred
  1 to 2.5 m from a uniform point of the path's ground projection, in a uniform
  direction; one that touches the start footprint grown by 0.3 m is drawn again.

**Classes.** *Planned*: a plan came back and it passes every invariant
(``planner.publication_problems``: ``invariants.plan_violations`` with the exact derivative
checks on the problem's resampling, as the planner checks before publishing); *refused*:
the core raised one of its documented input errors before searching (an exact check:
a start or path out of reach, the start on an obstacle); *failed*: anything else.
Per method: counts, planning time (median, p95), the torque step at handovers (largest
``|tau_new(0) - tau_running(t_h)|`` over actuators), how often the publication check
rejected the search's best, and the published cost against eq 21 recomputed by the
trapezoid rule over the published samples.

**Cores.** ``make bench`` runs every row pinned to one core, hence with one thread;
``python -m bench`` then plans the requests once more with the default method outside that
pin, on every core as the library and ``mobman-plan`` do by default: a population's rows
split over the cores (:mod:`mobman_ros.core.threads`, the same plans to the bit), the row
"general, N threads". The planner node uses one thread unless its ``planning_threads``
parameter says otherwise.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from mobman_ros.core.dynamics import actuator_torques
from mobman_ros.core.errors import PlanningInputError
from mobman_ros.core.handover import scenario_from_state, state_at
from mobman_ros.core.kinematics import forward_kinematics, manipulability
from mobman_ros.core.planner import RETRIES, plan_scenario, publication_problems
from mobman_ros.core.problem import PlanningProblem
from mobman_ros.core.scenario import Scenario

SEED = 9
COUNT = 300
MIN_DURATION = 2.0  # s, the shortest request: a path with its join takes at least this
# cos(theta5 + theta6) of a start at rest: the forearm points away from the column. A start
# next to the forearm-vertical singularity fixes eq 45's other branch for the whole plan
# (README, "Elbow branch"); on an earlier draw of this generator all 8 such starts failed.
MIN_FOREARM_OUTWARD = 0.3
# Rows of the table: the scenario's method and the retries the planner may run after a
# search that found no publishable motion ("general, one search": the first search alone).
METHODS = {
    "general": ("general", RETRIES),
    "general, one search": ("general", ()),
    "paper": ("paper", ()),
}


@dataclass
class Request:
    """One generated request: the scenario to plan, and for a handover the state it leaves.

    running_tau: (5,) N m, the running plan's torques at the handover (None at rest).
    """

    index: int
    kind: str  # "rest" or "motion"
    scenario: Scenario  # as the general method plans it (the paper's: :meth:`for_method`)
    running_tau: np.ndarray | None
    waypoints: int
    length: float
    timed: bool
    obstacles: int
    state: tuple  # (template, q, points, times, qd, qdd, duration) for scenario_from_state

    def for_method(self, method: str) -> Scenario:
        """The request as ``method`` plans it: the planner node's ``scenario_from_state``
        with that method (the general method joins a path away from the end effector, the
        paper's prefixes the end effector's position)."""
        template, q, points, times, qd, qdd, duration = self.state
        return scenario_from_state(
            template.with_changes(method=method), q, points, times, qd=qd, qdd=qdd,
            duration=duration,
        )  # fmt: skip


def _template() -> Scenario:
    """Default scenario settings: paper's robot, GA 50 x 40, N = 20, eps = lam = 1."""
    return Scenario(waypoints=np.zeros((2, 3)), name="robustness")


def _rest_state(rng: np.random.Generator) -> np.ndarray:
    while True:
        q = np.array(
            [
                rng.uniform(-2.0, 2.0),
                rng.uniform(-2.0, 2.0),
                rng.uniform(-np.pi, np.pi),
                rng.uniform(-0.9, 0.9),
                rng.uniform(0.2, 1.0),
                rng.uniform(-2.2, -0.6),
            ]
        )
        if np.cos(q[4] + q[5]) >= MIN_FOREARM_OUTWARD:
            return q


def _path(rng: np.random.Generator, ee: np.ndarray, count: int, length: float) -> np.ndarray:
    """Waypoints (count, 3) from the end effector ee (3,), length m along the polyline."""
    direction = rng.uniform(-np.pi, np.pi)
    if count == 1:
        end = ee + length * np.array([np.cos(direction), np.sin(direction), 0.0])
        end[2] = np.clip(ee[2] + rng.uniform(-0.3, 0.3), 0.6, 1.9)
        return end[None, :]
    offset = min(rng.uniform(0.0, 0.5), 0.5 * length)
    up = rng.uniform(-0.5, 0.5)
    first = ee + offset * np.array([np.cos(direction) * np.cos(up), np.sin(direction) *
                                    np.cos(up), np.sin(up)])  # fmt: skip
    first[2] = np.clip(first[2], 0.6, 1.9)
    points = [first]
    segment = (length - offset) / (count - 1)
    heading = rng.uniform(-np.pi, np.pi)
    for _ in range(count - 1):
        heading += rng.uniform(-np.pi / 3, np.pi / 3)
        step = np.array([np.cos(heading), np.sin(heading), 0.0]) * segment
        nxt = points[-1] + step
        nxt[2] = np.clip(points[-1][2] + rng.uniform(-0.3, 0.3), 0.6, 1.9)
        points.append(nxt)
    return np.array(points)


def _timing(
    rng: np.random.Generator, ee: np.ndarray, points: np.ndarray, timed: bool
) -> tuple[np.ndarray | None, float]:
    speed = rng.uniform(0.4, 1.0)
    chord = np.linalg.norm(np.diff(np.vstack((ee, points)), axis=0), axis=1)
    length = float(chord.sum())
    duration = max(length / speed, MIN_DURATION)
    if timed and len(points) >= 2:
        stamps = np.concatenate(([0.0], np.cumsum(chord[1:])))
        stamps *= (duration * (1.0 - chord[0] / length)) / stamps[-1]
        return stamps, float(stamps[-1])
    return None, duration


def _obstacles(
    rng: np.random.Generator, q0: np.ndarray, points: np.ndarray, count: int
) -> tuple[np.ndarray, ...]:
    from mobman_ros.core.geometry import ObstacleSet

    robot = _template().robot
    out: list[np.ndarray] = []
    for _ in range(count):
        for _attempt in range(20):
            anchor = points[rng.integers(len(points)), :2]
            angle = rng.uniform(-np.pi, np.pi)
            centre = anchor + rng.uniform(1.0, 2.5) * np.array([np.cos(angle), np.sin(angle)])
            a, b = rng.uniform(0.15, 0.6, size=2)
            turn = rng.uniform(-np.pi, np.pi)
            c, s = np.cos(turn), np.sin(turn)
            corners = np.array([[-a, -b], [a, -b], [a, b], [-a, b]]) @ np.array([[c, s], [-s, c]])
            polygon = corners + centre
            hit = ObstacleSet((polygon,)).collides(
                q0[None, :2], q0[None, 2], robot.platform_length, robot.platform_width, margin=0.3
            )[0]
            if not hit:
                out.append(polygon)
                break
    return tuple(out)


def _request(rng: np.random.Generator, index: int, q: np.ndarray, qd, qdd, kind, tau):
    template = _template()
    ee = forward_kinematics(template.robot, q)
    count = int(rng.integers(1, 7))
    length = float(rng.uniform(0.5, 6.0))
    timed = bool(rng.random() < 0.5)
    points = _path(rng, ee, count, length)
    times, duration = _timing(rng, ee, points, timed)
    obstacles = _obstacles(rng, q, np.vstack((ee, points)), int(rng.integers(0, 4)))
    template = template.with_changes(obstacles=obstacles, name=f"robustness_{index}")
    state = (template, q, points, times, qd, qdd, duration if times is None else None)
    request = Request(
        index, kind, template, tau, count, length, times is not None, len(obstacles), state
    )
    request.scenario = request.for_method("general")
    return request


def _running_plan(rng: np.random.Generator):
    """A plan the robot executes when a moving request arrives (general method, from rest)."""
    template = _template()
    for _ in range(10):
        q = _rest_state(rng)
        ee = forward_kinematics(template.robot, q)
        angle = q[2] + rng.uniform(-0.5, 0.5)
        end = ee + rng.uniform(1.0, 3.0) * np.array([np.cos(angle), np.sin(angle), 0.0])
        scenario = scenario_from_state(template, q, end[None, :], duration=rng.uniform(4.0, 6.0))
        try:
            # by the GA the general method searched with until CMA-ES replaced it, so that
            # the running plans (hence the requests) do not change with the search under test
            result = plan_scenario(scenario, optimizer="genetic")
        except PlanningInputError:
            continue
        if result.plan is not None:
            return result.plan
    return None


def request(index: int, seed: int = SEED) -> Request:
    """Request ``index`` of the generator (its own draws: ``default_rng([seed, index])``)."""
    rng = np.random.default_rng([seed, index])
    if index % 3 == 2:
        plan = _running_plan(rng)
        if plan is not None:
            t_h = rng.uniform(0.3, 0.8) * plan.duration
            q, qd, qdd = state_at(plan, t_h)
            tau = actuator_torques(_template().robot, q, qd, qdd)
            return _request(rng, index, q, qd, qdd, "motion", tau)
    q = _rest_state(rng)
    return _request(rng, index, q, None, None, "rest", None)


def requests(count: int = COUNT, seed: int = SEED) -> list[Request]:
    """The generated requests (see the module docstring); deterministic in (count, seed)."""
    return [request(index, seed) for index in range(count)]


def _sampled_cost(problem: PlanningProblem, plan) -> float:
    """Eq 21 by the trapezoid rule over the published samples."""
    s = problem.scenario
    effort = np.einsum("sk,sk->s", plan.tau, plan.tau)
    w = manipulability(problem.robot, plan.q)
    return float(
        s.eps * np.trapezoid(effort, plan.t)
        + s.lam * np.trapezoid(problem.max_manipulability - w, plan.t)
    )


def classify(request: Request, method: str) -> dict:
    """Plan one request with one method and class the outcome."""
    row: dict = {"index": request.index, "kind": request.kind, "method": method}
    started, cpu = time.perf_counter(), time.process_time()
    try:
        kind, retries = METHODS[method]
        scenario = request.for_method(kind)
        problem = PlanningProblem(scenario)
        result = plan_scenario(scenario, problem=problem, retries=retries)
    except PlanningInputError as exc:
        row.update(outcome="refused", reason=str(exc), time_s=time.perf_counter() - started)
        return row
    row["time_s"] = time.perf_counter() - started  # problem set-up, search and checks
    row["cpu_s"] = time.process_time() - cpu  # the same on this process's CPU clock
    row["rejected"] = result.rejected
    row["searches"] = result.searches
    if result.plan is None:
        row.update(outcome="failed", reason=result.message)
        return row
    plan = result.plan
    problems = publication_problems(problem, plan)  # every invariant, as the planner checks
    if problems:
        row.update(outcome="failed", reason="; ".join(problems))
        return row
    row["outcome"] = "planned"
    cost = float(plan.metrics["cost"])
    row["cost"] = cost
    row["cost_mismatch"] = abs(_sampled_cost(problem, plan) - cost) / max(abs(cost), 1e-12)
    if request.running_tau is not None:
        row["torque_step"] = float(np.max(np.abs(plan.tau[0] - request.running_tau)))
        row["qdd_step"] = float(
            np.max(
                np.abs(
                    plan.qdd[0, [2, 4]]
                    - [scenario.start.heading_acceleration, scenario.start.shoulder_acceleration]
                )
            )
        )
    return row


CAUSES = ("no feasible motion found", "samples do not resolve the motion", "other")


def _cause(reason: str) -> str:
    """A failure's class: an empty search, the resolution check (the published samples do
    not resolve the motion: README, "Invariant tolerances"), or anything else."""
    if reason.startswith("no feasible motion"):
        return CAUSES[0]
    if "changes faster than its" in reason:
        return CAUSES[1]
    return CAUSES[2]


def _summary(rows: list[dict]) -> dict:
    outcomes = {k: sum(r["outcome"] == k for r in rows) for k in ("planned", "refused", "failed")}
    feasible = len(rows) - outcomes["refused"]
    times = np.array([r["time_s"] for r in rows if r["outcome"] != "refused"])
    cpu = np.array([r["cpu_s"] for r in rows if r["outcome"] != "refused"])
    steps = [r["torque_step"] for r in rows if "torque_step" in r]
    mismatch = [r["cost_mismatch"] for r in rows if "cost_mismatch" in r]
    planned = [r for r in rows if r["outcome"] == "planned"]
    by_kind = {}
    for kind in ("rest", "motion"):
        sub = [r for r in rows if r["kind"] == kind]
        by_kind[kind] = {
            k: sum(r["outcome"] == k for r in sub) for k in ("planned", "refused", "failed")
        }
    causes = dict.fromkeys(CAUSES, 0)
    for r in rows:
        if r["outcome"] == "failed":
            causes[_cause(r["reason"])] += 1
    return {
        "requests": len(rows),
        **outcomes,
        "failure_causes": causes,
        "by_kind": by_kind,
        "planned_of_feasible": outcomes["planned"] / feasible if feasible else math.nan,
        "time_median_ms": float(np.median(times) * 1e3) if times.size else math.nan,
        "time_p95_ms": float(np.percentile(times, 95) * 1e3) if times.size else math.nan,
        "cpu_median_ms": float(np.median(cpu) * 1e3) if cpu.size else math.nan,
        "cpu_p95_ms": float(np.percentile(cpu, 95) * 1e3) if cpu.size else math.nan,
        "cpu_max_ms": float(cpu.max() * 1e3) if cpu.size else math.nan,
        "planned_by_a_retry": sum(r.get("searches", 1) > 1 for r in planned),
        "handover_torque_step_max": max(steps) if steps else math.nan,
        "handover_torque_step_median": float(np.median(steps)) if steps else math.nan,
        "handovers_planned": len(steps),
        "best_rejected": sum(r.get("rejected", 0) > 0 for r in planned),
        "cost_mismatch_max": max(mismatch) if mismatch else math.nan,
        "costs": {str(r["index"]): r["cost"] for r in planned},  # to compare two runs
        "failures": [
            {"index": r["index"], "kind": r["kind"], "reason": r["reason"][:300]}
            for r in rows
            if r["outcome"] == "failed"
        ][:40],
        "refusals": [
            {"index": r["index"], "reason": r["reason"][:200]}
            for r in rows
            if r["outcome"] == "refused"
        ][:40],
    }


def measure(count: int = COUNT, seed: int = SEED, methods=METHODS) -> dict:
    """Generate, plan with every method, class; the summary per method and the settings."""
    from mobman_ros.core import kernels

    kernels.warm_up()
    generated = requests(count, seed)
    out: dict = {
        "count": count,
        "seed": seed,
        "kinds": {k: sum(r.kind == k for r in generated) for k in ("rest", "motion")},
        "timed": sum(r.timed for r in generated),
        "obstacles": sum(r.obstacles for r in generated),
        "ga": dataclasses.asdict(_template().ga),
        "methods": {},
    }
    for method in methods:
        rows = [classify(r, method) for r in generated]
        out["methods"][method] = _summary(rows)
    return out


def render(block: dict) -> list[str]:
    """Markdown table of :func:`measure`'s result."""
    ga = block["ga"]
    lines = [
        f"### 6. Robustness: {block['count']} generated requests (seed {block['seed']}; "
        f"{block['kinds']['rest']} at rest, {block['kinds']['motion']} handovers in motion, "
        f"{block['timed']} timed, {block['obstacles']} obstacles in all), GA "
        f"{ga['population_size']} x {ga['generations']}",
        "",
        "| method | planned | refused up front | failed | planned of feasible | failed: empty "
        "search / samples do not resolve the motion / other | at rest planned/failed | "
        "in motion planned/failed | median | p95 | "
        "CPU median | CPU p95 | CPU max | planned by a retry | "
        "best rejected by the publication check | largest torque step at a handover | "
        "published vs eq-21 cost over the samples |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- "
        "| --- | --- | --- |",
    ]
    for method, m in block["methods"].items():
        rest, motion = m["by_kind"]["rest"], m["by_kind"]["motion"]
        causes = m["failure_causes"]
        lines.append(
            f"| {method} | {m['planned']} | {m['refused']} | {m['failed']} | "
            f"{100 * m['planned_of_feasible']:.1f}% | "
            + " / ".join(str(causes[c]) for c in CAUSES)
            + " | "
            f"{rest['planned']}/{rest['failed']} | "
            f"{motion['planned']}/{motion['failed']} | {m['time_median_ms']:.0f} ms | "
            f"{m['time_p95_ms']:.0f} ms | {m['cpu_median_ms']:.0f} ms | "
            f"{m['cpu_p95_ms']:.0f} ms | {m['cpu_max_ms']:.0f} ms | {m['planned_by_a_retry']} | "
            f"{m['best_rejected']} of {m['planned']} | "
            f"{m['handover_torque_step_max']:.2f} N m | {100 * m['cost_mismatch_max']:.2g}% |"
        )
    lines.append("")
    return lines
