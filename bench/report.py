"""The benchmark table: Markdown, so the same text reads in a terminal and in the README."""

from __future__ import annotations

import math


def _ms(value: float) -> str:
    return f"{value:.0f} ms" if value >= 10 else f"{value:.1f} ms"


def _s(value: float) -> str:
    if value < 1.0:
        return _ms(1e3 * value)
    return f"{value:.2f} s" if value < 10 else f"{value:.0f} s"


def _cost(value: float) -> str:
    if not math.isfinite(value):
        return "none"
    return f"{value:.6g}"


def _rate(value: float) -> str:
    return f"{value:,.0f}".replace(",", " ")


def render(results: dict) -> str:
    m = results["machine"]
    lines = [
        f"## Benchmarks ({results['command']}, {results['date']})",
        "",
        f"Machine: {m['nproc']} cores ({m['cpu_model']}), load average "
        f"{' '.join(str(v) for v in m['load_average'])} at the start; measured on one core "
        f"(#{results.get('core')}), OPENBLAS_NUM_THREADS={m['openblas_threads']}; "
        + ", ".join(f"{k} {v}" for k, v in m["versions"].items() if v),
        "",
    ]
    if "planning" in results:
        lines += _planning(results)
    if "one_at_a_time" in results:
        lines += _one_at_a_time(results["one_at_a_time"])
    if "dynamics" in results:
        lines += _dynamics(results["dynamics"])
    if "quality" in results:
        lines += _quality(results["quality"])
    if "node_latency" in results:
        lines += _node(results["node_latency"])
    if "robustness" in results:
        from bench.robustness import render as robustness_table

        lines += robustness_table(results["robustness"])
    lines.append(f"Bench wall time: {results['bench_seconds']:.0f} s.")
    return "\n".join(lines)


def _planning(results: dict) -> list[str]:
    planning = results["planning"]
    first = next(iter(planning.values()))
    lines = [
        f"### 1. Planning time, paper configuration (population 50, 40 generations, N = 20), "
        f"{first['seeds']} seeds",
        "",
        "| scenario | median | range | set-up | GA evaluations | GA operators "
        "| sampling + checks | evaluations/s (evaluate) | evaluations/s (whole plan) "
        "| feasible |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    rows = [(name, row, "") for name, row in planning.items()]
    rows += [(name, row, " (numpy path)") for name, row in results["planning_numpy"].items()]
    for name, row, note in rows:
        plan, parts = row["plan_ms"], row["parts_ms_median"]
        lines.append(
            f"| {name}{note} | {_ms(plan['median'])} | {_ms(plan['min'])} - {_ms(plan['max'])} "
            f"| {_ms(parts['setup'])} | {_ms(parts['ga_evaluate'])} "
            f"| {_ms(parts['ga_operators'])} | {_ms(parts['sample_and_check'])} "
            f"| {_rate(row['evaluations_per_s'])} | {_rate(row['plan_evaluations_per_s'])} "
            f"| {row['feasible']:.0%} |"
        )
    numpy_row = results["planning_numpy"].get("paper_mixed")
    kernel_row = planning.get("paper_mixed")
    if numpy_row and kernel_row:
        speedup = numpy_row["plan_ms"]["median"] / kernel_row["plan_ms"]["median"]
        evaluate = kernel_row["evaluations_per_s"] / numpy_row["evaluations_per_s"]
        lines += [
            "",
            f"Compiled kernels against the numpy reference path, same run: plan x{speedup:.1f}, "
            f"evaluation x{evaluate:.1f}.",
        ]
    return lines + [""]


def _one_at_a_time(row: dict) -> list[str]:
    t = row["ga_s_median"]
    return [
        f"### 2. The same GA, one individual per fitness call ({row['scenario']}, "
        f"{row['fitness_calls_per_run']} calls per run, median of {row['seeds']} seeds)",
        "",
        "| evaluation | GA wall time | ratio |",
        "| --- | --- | --- |",
        f"| vectorised, compiled kernels (the planner) | {_s(t['vectorised_kernels'])} | 1 |",
        f"| vectorised, numpy path | {_s(t['vectorised_numpy'])} | "
        f"{t['vectorised_numpy'] / t['vectorised_kernels']:.1f} |",
        f"| one per call, numpy path (a Python fitness function) "
        f"| {_s(t['one_at_a_time_numpy'])} "
        f"| {row['ratio_one_at_a_time_numpy_to_vectorised_kernels']:.0f} |",
        f"| one per call, compiled kernels | {_s(t['one_at_a_time_kernels'])} "
        f"| {row['ratio_one_at_a_time_kernels_to_vectorised_kernels']:.1f} |",
        "",
        f"Vectorisation alone (numpy path, one per call / batch): "
        f"x{row['ratio_one_at_a_time_numpy_to_vectorised_numpy']:.0f}. Same best cost in "
        f"every way: {'yes' if row['same_best_cost'] else 'NO'}.",
        "",
    ]


def _dynamics(row: dict) -> list[str]:
    if not row.get("available"):
        return ["### 3. Dynamics against Pinocchio", "", f"Not run: {row['reason']}", ""]
    rates = row["states_per_s"]
    lines = [
        f"### 3. Dynamics: batched Newton-Euler against Pinocchio's RNEA ({row['states']} "
        "random states)",
        "",
        f"Agreement of [Fx, Fy, tau_p, tau4, tau5, tau6]: max |difference| "
        f"{row['max_abs_difference']:.1e} (N, N m), max relative "
        f"{row['max_relative_difference']:.1e}, max difference / coordinate scale "
        f"{row['max_difference_over_scale']:.1e}; Pinocchio's holding torque tau5 = "
        f"{row['holding_torque_tau5_pinocchio']:.3f} N m (MODEL.md: 83.39).",
        "",
        "| implementation | states/s | ratio to Pinocchio batch |",
        "| --- | --- | --- |",
    ]
    names = {
        "ours_kernel_batch": "ours, compiled kernel, batch",
        "ours_numpy_batch": "ours, numpy, batch (dynamics.generalized_forces)",
        "pinocchio_batch_cpp": "Pinocchio rneaInParallel, 1 thread, batch",
        "pinocchio_python_loop": "Pinocchio pin.rnea, one call per state",
    }
    for key, label in names.items():
        if key in rates:
            ratio = rates[key] / rates["pinocchio_batch_cpp"]
            lines.append(f"| {label} | {_rate(rates[key])} | {ratio:.2f} |")
    return lines + [""]


def _quality(q: dict) -> list[str]:
    methods = q["methods"]
    lines = [
        f"### 4. Solution quality at {q['budget']} evaluations, {q['seeds']} seeds",
        "",
        "Cost of eq 21 (lower is better). *Via-points*: the best valid, torque-abiding "
        "individual, the figure every optimizer minimises. *Publishable*: the cheapest one "
        "whose finely sampled plan passes the planner's checks (what plan_scenario would "
        "publish). Within 1%: share of seeds within 1% of the best known.",
        "",
        "| scenario | method | via-points: median | worst | within 1% "
        "| publishable: median | worst | within 1% | time per run |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, block in q.items():
        if not isinstance(block, dict) or "methods" not in block:
            continue
        lines.append(
            f"| {name} | best known | {_cost(block['best_known'])} | | "
            f"| {_cost(block['best_known_publishable'])} | | | |"
        )
        for method in methods:
            r = block["methods"][method]
            lines.append(
                f"| | {method} | {_cost(r['median_best'])} | {_cost(r['worst_best'])} "
                f"| {r['within_1pct_best']:.0%} | {_cost(r['median_publishable'])} "
                f"| {_cost(r['worst_publishable'])} | {r['within_1pct_publishable']:.0%} "
                f"| {_s(r['seconds_median'])} |"
            )
    long_budget = next(
        (b["long_budget"] for b in q.values() if isinstance(b, dict) and "long_budget" in b), 0
    )
    return lines + [
        "",
        f"Best known: the best of one {long_budget}-evaluation run per method and of every "
        "run above.",
        "",
    ]


def _node(row: dict) -> list[str]:
    lines = ["### 5. Planner node, path published to trajectories received", ""]
    if not row.get("available"):
        reason = row.get("reason") or f"exit code {row.get('exit_code')}"
        lines.append(f"Not available: {reason}")
        if row.get("stderr_tail"):
            lines += ["", "```", row["stderr_tail"], "```"]
        return lines + [""]
    figures = row.get("figures")
    if isinstance(figures, dict):
        lines += [f"- {key}: {value}" for key, value in figures.items()]
    else:
        lines += ["```", row.get("output_tail", ""), "```"]
    return lines + [""]
