"""The general planning method: free goals and interior shape terms, scored on the plan's grid.

The paper's genome (eq 40) holds the four boundary accelerations of heading theta3 and
shoulder theta5 with fixed goals; it cannot shape the heading along a curved path and it is
ranked on the 20 via-points while the plan is published at ``output_dt``. The general method
(``Scenario.method == "general"``, the default) changes the parameterisation and the grid,
and keeps the model, the dynamics, eq 21 and every MODEL.md invariant:

- **Genes** ``x = [heading_goal, shoulder_goal, heading_1..K, shoulder_1..K, settle]``
  (rad; settle in s). Each encoded joint is its start value, plus the step to its free goal
  by the quintic smoothstep over T (:func:`goal_profile`: eqs 29-39's quintic from rest to
  rest), plus the start state's own motion ``(v0 t + a0 t^2 / 2) w(t / settle)``
  (:func:`start_profile`: v0, a0 the rate and acceleration at t = 0, zeros at rest, the
  running plan's in a handover; gone after ``settle``, so a fast start can brake quickly),
  plus K interior *shape bumps* ``a_k phi((t - c_k) / w)``, ``phi(s) = (1 - s^2)^5`` on
  ``|s| < 1`` (C4: value and four derivatives vanish at the support's ends), centres
  ``c_k = (k + 1) T / (K + 1)``, half width ``w = T / (K + 1)``; the first and last bump end
  exactly at 0 and T, so the start state and the rest at the end are untouched. The heading
  goal's box spans the automatic goal (direction of travel, or ``goal.heading`` when given)
  and the start heading, widened by ``GOAL_HEADING_SPAN`` on both sides; the shoulder goal's
  box is the shoulder's joint bounds (the search holds every joint ``BOUND_MARGIN`` inside).
- **Grid.** Every individual is evaluated on the published sample times (every
  ``output_dt``): the platform steps along its heading (``PLATFORM_SUBSTEPS`` steps per
  sample) exactly as the published plan does, so the published plan *is* the evaluated
  motion and its cost (eq 21, trapezoid rule over the published samples) is the
  optimiser's.
- **Feasibility inside the search.** Joint bounds, torque bounds (hard), eq-45 reach, the
  forearm and along-heading conditions, the platform step and collisions of the footprint
  grown by ``safety_margin`` plus half the largest motion of any footprint point between
  neighbouring samples (which covers the sweep between samples) are all scored; an
  infeasible individual is invalid with a graded ``violation`` (sum over samples of the
  normalised size of every violation; a footprint hit counts ``kernels.HIT_FLOOR`` plus
  its depth into the obstacle per ``BOUND_SCALE``) that the search uses to rank it below
  every feasible one and towards feasibility. No eq-41 regeneration.
- **Search.** The paper's GA with :meth:`GeneralMotion.initial_guesses` (the neutral
  motions the path gives by inverse kinematics) in its first rows; optionally CMA-ES runs
  from them (:mod:`mobman_ros.core.optimizers.cmaes`). The planner's last retries refine
  the closest motion an earlier search found in another genome: :meth:`GeneralMotion.fitted`
  carries it over (``mobman_ros.core.planner.RETRIES``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mobman_ros.core import kernels
from mobman_ros.core.inverse_kinematics import (
    elbow_from_height,
    reach_profile,
    whole_body_state,
)
from mobman_ros.core.kinematics import manipulability_of
from mobman_ros.core.trajectories import Profile

# Interior shape bumps per encoded joint.
SHAPE_TERMS = 3
# Shortest time the start state's own motion may take to die out (the settle gene), s.
MIN_SETTLE = 0.3
# Half width of the heading goal's box around the automatic goal, rad.
GOAL_HEADING_SPAN = 0.5 * np.pi
# Bounds of the bump amplitudes, rad (heading, shoulder).
HEADING_SHAPE_SPAN = 1.0
SHOULDER_SHAPE_SPAN = 0.6
# Platform steps per sample interval: the stepped platform (second order in the step) keeps
# within 0.08 mm of the unicycle integral of its own speed and heading on the paper scenarios
# (1 step: 0.5 to 0.9 mm, enough for the fake robot's executed slip to exceed 1 mm/s).
PLATFORM_SUBSTEPS = 4
# The search's joint bounds are the robot's less this on each side, rad (see __init__).
BOUND_MARGIN = 0.05
# Weights of the violation measure: joint-bound excess per 0.1 rad, torque excess per bound.
BOUND_SCALE = 0.1


def gene_names(terms: int = SHAPE_TERMS) -> tuple[str, ...]:
    """Names of the general genome's genes, in order."""
    return (
        "heading_goal",
        "shoulder_goal",
        *(f"heading_shape_{k + 1}" for k in range(terms)),
        *(f"shoulder_shape_{k + 1}" for k in range(terms)),
        "settle_time",
    )


def shape_terms_of(genes: int) -> int:
    """The shape bumps per encoded joint of a general genome of ``genes`` genes."""
    terms, odd = divmod(genes - 3, 2)
    if odd or terms < 0:
        raise ValueError(f"{genes} genes is not a general genome (3 + 2 K)")
    return terms


def goal_profile(duration: float, t: np.ndarray) -> Profile:
    """The quintic smoothstep ``10 s^3 - 15 s^4 + 6 s^5``, ``s = t / T``, and its rates:
    0 to 1 from rest to rest with zero acceleration at both ends (eqs 29-39's quintic)."""
    u = np.asarray(t, float) / duration
    return (
        u**3 * (10 - 15 * u + 6 * u * u),
        30 * u * u * (1 - u) ** 2 / duration,
        60 * u * (1 - u) * (1 - 2 * u) / duration**2,
    )


def start_profile(rate: float, acceleration: float, settle: np.ndarray, t: np.ndarray) -> Profile:
    """The start state's own motion, ``(v0 t + a0 t^2 / 2) w(t / tau)``, and its rates.

    rate v0, acceleration a0 at t = 0; settle tau: (P,) s; t: (S,). ``w(s) = 1 - (35 s^4 -
    84 s^5 + 70 s^6 - 20 s^7)`` on [0, 1), 0 after: 1 with three zero derivatives at 0, 0
    with three zero derivatives at 1, so the term starts with exactly ``v0`` and ``a0`` and
    is gone (C3) after ``tau``. Returns three (P, S) arrays (rad, rad/s, rad/s^2).
    """
    tau = np.asarray(settle, float)[:, None]
    t = np.asarray(t, float)[None, :]
    inside = t < tau
    # the window at the samples inside it only (0 after), each power taken once
    tau_in = np.broadcast_to(tau, inside.shape)[inside]
    u = np.clip(np.broadcast_to(t, inside.shape)[inside] / tau_in, 0.0, 1.0)
    u_3, rest = u**3, 1 - u
    w, w_1, w_2 = (np.zeros(inside.shape) for _ in range(3))
    w[inside] = 1 - u**4 * (35 - 84 * u + 70 * u * u - 20 * u_3)
    w_1[inside] = -140 * u_3 * rest**3 / tau_in
    w_2[inside] = -420 * u * u * rest**2 * (1 - 2 * u) / tau_in**2
    p, p_1, p_2 = rate * t + 0.5 * acceleration * t * t, rate + acceleration * t, acceleration
    return p * w, p_1 * w + p * w_1, p_2 * w + 2 * p_1 * w_1 + p * w_2


def refine(times: np.ndarray, substeps: int) -> np.ndarray:
    """``substeps`` equal steps in every interval of ``times`` (S,): (F,), F = (S - 1)
    substeps + 1, with ``times`` exactly at every ``substeps``-th point."""
    times = np.asarray(times, float)
    if substeps == 1:
        return times.copy()
    fractions = np.arange(substeps) / substeps
    inner = times[:-1, None] + fractions[None, :] * np.diff(times)[:, None]
    return np.append(inner.ravel(), times[-1])


def shape_basis(duration: float, t: np.ndarray, terms: int = SHAPE_TERMS) -> Profile:
    """The K shape bumps and their first two derivatives at times t (S,): three (K, S).

    Bump k is ``phi((t - c_k) / w)``, ``phi(s) = (1 - s^2)^5`` for ``|s| < 1`` else 0,
    ``c_k = (k + 1) T / (K + 1)``, ``w = T / (K + 1)`` (s; rad per unit amplitude).
    """
    w = duration / (terms + 1)
    centres = w * np.arange(1, terms + 1)
    s = (np.asarray(t, float)[None, :] - centres[:, None]) / w
    support = np.abs(s) < 1.0
    g = np.where(support, 1.0 - s * s, 0.0)
    # the powers on each bump's support only (0 ** n is exactly 0 off it)
    g_in = g[support]
    g_3, g_4, pos = (np.zeros(g.shape) for _ in range(3))
    g_3[support], g_4[support], pos[support] = g_in**3, g_in**4, g_in**5
    vel = -10.0 * s * g_4 / w
    acc = (-10.0 * g_4 + 80.0 * s * s * g_3) / w**2
    return pos, vel, acc


@dataclass
class SampledMotion:
    """A population's motion on the sample grid and its figures.

    q, qd, qdd: (P, S, 6); tau: (P, S, 5) N m; cost, total_torque, manipulability_sum,
    violation: (P,); valid: (P,) no violation at any sample; sample_ok: (P, S).
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    cost: np.ndarray
    total_torque: np.ndarray
    manipulability_sum: np.ndarray
    violation: np.ndarray
    valid: np.ndarray
    sample_ok: np.ndarray


class GeneralMotion:
    """The general method's motion model for one problem (see the module docstring).

    problem: the :class:`~mobman_ros.core.problem.PlanningProblem` whose start ``q0``,
    elbow branch, robot, obstacles and scenario it uses; times: (S,) the sample grid (s).
    """

    def __init__(self, problem, times: np.ndarray, terms: int = SHAPE_TERMS) -> None:
        s = problem.scenario
        self.problem = problem
        self.robot = problem.robot
        self.terms = terms
        self.times = np.asarray(times, float)
        self.substeps = PLATFORM_SUBSTEPS
        self.fine_times = refine(self.times, self.substeps)
        self.ee_fine = problem.path.sample(self.fine_times)
        self.ee = tuple(a[:: self.substeps] for a in self.ee_fine)
        self.via_ee_z = tuple(a[:, 2] for a in problem.via_ee)
        self.basis_fine = shape_basis(s.duration, self.fine_times, terms)
        self.basis = tuple(b[:, :: self.substeps] for b in self.basis_fine)
        self.via_basis = shape_basis(s.duration, problem.via_times, terms)
        start = s.start
        self.start_heading = (float(problem.q0[2]), start.heading_rate, start.heading_acceleration)
        self.start_shoulder = (
            float(problem.q0[4]),
            start.shoulder_rate,
            start.shoulder_acceleration,
        )
        (s_lo, s_hi) = problem.robot.arm_joint_limits[1]
        # the heading goal's box spans the automatic goal and the start heading, +-SPAN
        centre, here = problem.goal_heading, float(problem.q0[2])
        low, high = min(centre, here), max(centre, here)
        self.lower = np.array(
            [
                low - GOAL_HEADING_SPAN,
                s_lo,
                *([-HEADING_SHAPE_SPAN] * terms),
                *([-SHOULDER_SHAPE_SPAN] * terms),
                min(MIN_SETTLE, s.duration),
            ]
        )
        self.upper = np.array(
            [
                high + GOAL_HEADING_SPAN,
                s_hi,
                *([HEADING_SHAPE_SPAN] * terms),
                *([SHOULDER_SHAPE_SPAN] * terms),
                s.duration,
            ]
        )
        self._limits = np.asarray(self.robot.torque_limits, float)
        # the search keeps BOUND_MARGIN inside the joint bounds: a plan at a bound leaves a
        # handover from it no room to turn (the start state fixes the first samples)
        limits = np.asarray(self.robot.arm_joint_limits, float)
        self._arm_limits = limits + np.array([BOUND_MARGIN, -BOUND_MARGIN])
        r = self.robot
        self._half_diagonal = 0.5 * float(np.hypot(r.platform_length, r.platform_width))
        self._edges = kernels.obstacle_edges(problem.obstacles.polygons)
        self._basis_stack = np.ascontiguousarray(np.stack(self.basis_fine))
        self._sigma_fine = np.ascontiguousarray(np.stack(goal_profile(s.duration, self.fine_times)))
        self._sigma_via = np.ascontiguousarray(goal_profile(s.duration, problem.via_times)[0])

    def initial_guesses(self) -> np.ndarray:
        """Seeds (M, D) for the search: the neutral motion (heading to the automatic goal,
        shoulder held at its start value, no shape terms, settle time mid-box) and that
        motion with the heading goal turned by +-0.5 rad."""
        shoulder = float(np.clip(self.start_shoulder[0], self.lower[1], self.upper[1]))
        centre = self.problem.goal_heading
        rows = np.zeros((3, self.lower.size))
        rows[:, 0] = centre + np.array([0.0, 0.5, -0.5])
        rows[:, 1] = shoulder
        rows[:, -1] = 0.5 * (self.lower[-1] + self.upper[-1])
        return np.clip(rows, self.lower, self.upper)

    def fitted(self, x: np.ndarray, source: GeneralMotion) -> np.ndarray:
        """Genes (D,) of this genome for the motion of genes x (D',) of ``source``'s genome:
        the same goals and settle time, and the shape amplitudes whose bumps fit
        ``source``'s bumps best on the platform's sub-step grid (least squares; exact for
        the same genome), within this genome's bounds."""
        x = np.asarray(x, float)
        k, terms = source.terms, self.terms
        genes = np.zeros(self.lower.size)
        genes[[0, 1, -1]] = x[[0, 1, -1]]
        for joint in range(2):
            shape = x[2 + joint * k : 2 + (joint + 1) * k] @ source.basis_fine[0]
            amplitudes = np.linalg.lstsq(self.basis_fine[0].T, shape, rcond=None)[0]
            genes[2 + joint * terms : 2 + (joint + 1) * terms] = amplitudes
        return np.clip(genes, self.lower, self.upper)

    # -- encoded joints ----------------------------------------------------------------
    def encoded(
        self, x: np.ndarray, via: bool = False, fine: bool = False
    ) -> tuple[Profile, Profile]:
        """Heading and shoulder profiles (P, S) of genes x (P, D): on the sample grid, at the
        via-points (``via``) or on the platform's sub-step grid (``fine``)."""
        x = np.atleast_2d(x)
        T = self.problem.scenario.duration
        times, basis = self.times, self.basis
        if via:
            times, basis = self.problem.via_times, self.via_basis
        elif fine:
            times, basis = self.fine_times, self.basis_fine
        k = self.terms
        sigma = self._sigma_fine if fine and not via else goal_profile(T, times)
        out = []
        for goal, amplitudes, (q0, v0, a0) in (
            (x[:, 0], x[:, 2 : 2 + k], self.start_heading),
            (x[:, 1], x[:, 2 + k : 2 + 2 * k], self.start_shoulder),
        ):
            own = start_profile(v0, a0, x[:, -1], times)
            span = (goal - q0)[:, None]
            base = (q0 + span * sigma[0], span * sigma[1] + own[1], span * sigma[2] + own[2])
            base = (base[0] + own[0], base[1], base[2])
            out.append(tuple(b + amplitudes @ phi for b, phi in zip(base, basis, strict=True)))
        return out[0], out[1]

    # -- the whole evaluation ---------------------------------------------------------
    def platform_pass(self, x: np.ndarray) -> tuple:
        """The encoded joints, the elbow and the reach of genes x (P, D) at the samples and
        the platform stepped between them: ``heading, shoulder, elbow, reach`` (profiles of
        (P, S)), ``elbow_ok`` (P, S), ``platform`` (P, S, 2), ``stepped, hits, depth`` (P, S)
        (:func:`mobman_ros.core.kernels.step_platforms` on the sub-step grid)."""
        robot, m = self.robot, self.substeps
        heading_f, shoulder_f = self.encoded(x, fine=True)
        z_f = tuple(a[:, 2] for a in self.ee_fine)
        elbow_f, elbow_ok_f = elbow_from_height(robot, shoulder_f, z_f, self.problem.branch)
        reach_f = reach_profile(robot, shoulder_f, elbow_f)
        platform, stepped, hits, depth = self.problem.backend.step_platforms(
            self.problem.q0[:2],
            heading_f[0],
            self.ee_fine[0][:, :2],
            reach_f[0],
            self._edges,
            0.5 * robot.platform_length,
            0.5 * robot.platform_width,
            self.problem.scenario.safety_margin,
            self._half_diagonal,
            m,
        )
        heading, shoulder, elbow, reach = (
            tuple(a[..., ::m] for a in profile)
            for profile in (heading_f, shoulder_f, elbow_f, reach_f)
        )
        elbow_ok = elbow_ok_f[..., ::m]
        return heading, shoulder, elbow, reach, elbow_ok, platform, stepped, hits, depth

    def rollout(self, x: np.ndarray) -> SampledMotion:
        """The motion of a population x (P, D) on the sample grid, with cost and violations."""
        x = np.atleast_2d(np.asarray(x, float))
        robot, scenario = self.robot, self.problem.scenario
        heading, shoulder, elbow, reach, elbow_ok, platform, stepped, hits, depth = (
            self.platform_pass(x)
        )
        q, qd, qdd, speed_ok = whole_body_state(platform, heading, shoulder, elbow, reach, self.ee)
        finite = np.all(np.isfinite(q) & np.isfinite(qd) & np.isfinite(qdd), axis=-1)
        tau = self.problem.backend.actuator_torques(self.problem, q, qd, qdd)
        finite &= np.all(np.isfinite(tau), axis=-1)
        lo, hi = self._arm_limits[:, 0], self._arm_limits[:, 1]
        arm = q[..., 3:]
        bound_excess = np.sum(np.maximum(lo - arm, 0.0) + np.maximum(arm - hi, 0.0), axis=-1)
        torque_excess = np.sum(np.maximum(np.abs(tau) - self._limits, 0.0) / self._limits, -1)
        sample_bad = (
            (~elbow_ok).astype(float)
            + (~stepped)
            + (~speed_ok)
            + np.where(hits, kernels.HIT_FLOOR + depth / BOUND_SCALE, 0.0)
            + 10.0 * (~finite)
            + np.where(finite, bound_excess / BOUND_SCALE + torque_excess, 0.0)
        )
        sample_ok = sample_bad == 0.0
        violation = sample_bad.sum(axis=-1)
        valid = violation == 0.0
        effort = np.einsum("psk,psk->ps", tau, tau)
        total_torque = np.trapezoid(effort, self.times, axis=-1)
        w = manipulability_of(robot, shoulder[0], elbow[0])
        deficit = np.trapezoid(self.problem.max_manipulability - w, self.times, axis=-1)
        cost = scenario.eps * total_torque + scenario.lam * deficit
        valid &= np.isfinite(cost)
        return SampledMotion(
            q=q,
            qd=qd,
            qdd=qdd,
            tau=tau,
            cost=np.where(valid, cost, np.inf),
            total_torque=total_torque,
            manipulability_sum=self.via_manipulability(x),
            violation=np.where(np.isfinite(violation), violation, 1e9),
            valid=valid,
            sample_ok=sample_ok,
        )

    def figures(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """``cost, valid, violation, total_torque, manipulability_sum`` (P,) of genes x (P, D):
        :meth:`rollout`'s figures, by the problem's backend (the compiled kernel does the
        same arithmetic; test/core/test_kernels.py holds the two equal)."""
        x = np.ascontiguousarray(np.atleast_2d(x), dtype=float)
        return self.problem.backend.general_population(self, x)

    def explain(self, x: np.ndarray, limit: int = 3) -> list[str]:
        """What keeps genes x (D,) from being feasible, worst first, in a user's terms:
        each broken condition with its size, its first time and how long it lasts."""
        m = self.rollout(np.atleast_2d(x)[:1])
        t = self.times
        robot = self.robot
        q, tau = m.q[0], m.tau[0]
        found: list[tuple[float, str]] = []

        def span(mask: np.ndarray) -> str:
            where = t[mask]
            return f"from t = {where[0]:.2f} s for {mask.sum()} of {t.size} samples"

        names = ("right wheel", "left wheel", "arm yaw", "shoulder", "elbow")
        for j, name in enumerate(names):
            limit_j = robot.torque_limits[j]
            over = np.abs(tau[:, j]) > limit_j
            if over.any():
                peak = float(np.abs(tau[:, j]).max())
                found.append(
                    (
                        over.sum() * peak / limit_j,
                        f"{name} torque {peak:.1f} N m against its {limit_j:g} N m bound "
                        f"{span(over)}",
                    )
                )
        for j, name in enumerate(("arm yaw", "shoulder", "elbow")):
            lo, hi = self._arm_limits[j]
            value = q[:, 3 + j]
            over = (value < lo) | (value > hi)
            if over.any():
                excess = float(np.max(np.maximum(lo - value, value - hi)))
                found.append(
                    (
                        over.sum() * (1 + excess),
                        f"{name} beyond [{lo:.2f}, {hi:.2f}] rad (its bounds less "
                        f"{BOUND_MARGIN:g} rad) by {excess:.2f} rad "
                        f"{span(over)}",
                    )
                )
        *_, elbow_ok, _, _, hits, depth = self.platform_pass(np.atleast_2d(x)[:1])
        if (~elbow_ok[0]).any():
            bad = ~elbow_ok[0]
            found.append(
                (bad.sum(), f"the path's height is out of the arm's reach (eq 45) {span(bad)}")
            )
        hits = hits[0] & elbow_ok[0]
        if hits.any():
            found.append(
                (
                    hits.sum() * (1 + float(depth[0].max()) / BOUND_SCALE),
                    "the footprint (grown by the safety margin and its sweep between "
                    f"samples) reaches up to {depth[0].max():.2f} m into an obstacle "
                    f"{span(hits)}",
                )
            )
        rest = ~m.sample_ok[0] & elbow_ok[0] & ~hits
        if not found and rest.any():
            found.append(
                (
                    rest.sum(),
                    "the platform cannot follow along its heading (a sideways step or the "
                    f"arm across the heading) {span(rest)}",
                )
            )
        found.sort(key=lambda item: -item[0])
        return [text for _, text in found[:limit]]

    def via_manipulability(self, x: np.ndarray) -> np.ndarray:
        """Sum of w over the N via-points (the paper's figure), (P,): w needs only the
        shoulder and the elbow, which follow from the shoulder and the path's height."""
        _, shoulder = self.encoded(x, via=True)
        elbow, _ = elbow_from_height(self.robot, shoulder, self.via_ee_z, self.problem.branch)
        return manipulability_of(self.robot, shoulder[0], elbow[0]).sum(axis=-1)
