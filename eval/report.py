"""Tables, figures and an index for one run folder."""

from __future__ import annotations

import json
import shutil
from collections import Counter
from pathlib import Path

from .plots import write_plots
from .runner import ran_as_planned, read_results
from .tables import write_tables

__all__ = ["current_results", "write_report"]


def current_results(results: list[dict], jobs: list[dict]) -> tuple[list[dict], int, int]:
    """The results that belong to the plan: ``(kept, superseded, unplanned)``.

    A line whose policy or detector version differs from its planned episode's is of weights that
    were retrained since (:func:`~eval.runner.ran_as_planned`, the rule ``--resume`` follows); a resumed
    run stopped part-way still holds such lines for the episodes it has not run again, and they must
    not fill its tables. A line no planned episode has (a policy the suite no longer names) is left out
    too. Without a plan every line is kept.

    :param results: per-episode records (``read_results``)
    :param jobs: the plan's episodes (``plan.json``'s ``jobs``)
    """
    if not jobs:
        return results, 0, 0
    planned = {job["id"]: job for job in jobs}
    kept, superseded, unplanned = [], 0, 0
    for record in results:
        job = planned.get(record["id"])
        if job is None:
            unplanned += 1
        elif not ran_as_planned(record, job.get("policy_version", ""), job.get("detector_version")):
            superseded += 1
        else:
            kept.append(record)
    return kept, superseded, unplanned


def write_report(run_dir: Path | str, out: Path | str) -> Path:
    """Write the tables and figures of ``run_dir`` to ``out``; returns ``out``."""
    run_dir, out = Path(run_dir), Path(out)
    results = read_results(run_dir)
    if not results:
        raise FileNotFoundError(f"no finished episodes in {run_dir / 'results.jsonl'}")
    plan = run_dir / "plan.json"
    plan_data = json.loads(plan.read_text()) if plan.is_file() else {}
    results, superseded, unplanned = current_results(results, plan_data.get("jobs", []))
    if not results:
        raise FileNotFoundError(f"no episodes in {run_dir / 'results.jsonl'} are of the versions its plan names "
                                f"({superseded} superseded, {unplanned} not planned): resume the run first")
    out.mkdir(parents=True, exist_ok=True)
    # rows follow the plan (the suites' order of policies), not the order episodes finished in: a resumed
    # run appends a retrained policy's episodes at the end of results.jsonl
    order = {job["id"]: i for i, job in enumerate(plan_data.get("jobs", []))}
    results = sorted(results, key=lambda r: order.get(r["id"], len(order)))
    write_tables(results, out, plan_data.get("tables"), plan_data.get("primary"))
    figures = write_plots(results, out)
    # the per-episode results and the plan travel with the tables, so `harness tables OUT` rebuilds them anywhere
    for name in ("run.json", "timing.json", "manifest.json", "results.jsonl", "plan.json"):
        if (run_dir / name).is_file() and run_dir.resolve() != out.resolve():
            shutil.copy2(run_dir / name, out / name)
    meta = json.loads((run_dir / "run.json").read_text()) if (run_dir / "run.json").is_file() else {}
    lines = [f"# Results of `{meta.get('suite', '?')}` at scale `{meta.get('scale', '?')}`", "",
             f"{len(results)} episodes from `{run_dir}` (`results.jsonl` here). "
             f"Regenerate with `harness tables {out} --out {out}`.", ""]
    resume = f"`harness run {meta.get('suite', 'SUITE')} --scale {meta.get('scale', 'SCALE')} --resume --out {run_dir}`"
    planned = {j["id"] for j in plan_data.get("jobs", [])}
    finished = planned & {r["id"] for r in results}
    if planned and len(finished) < len(planned):
        of_suite = Counter(j["suite"] for j in plan_data["jobs"])  # in plan order
        run_of_suite = Counter(j["suite"] for j in plan_data["jobs"] if j["id"] in finished)
        done = [s for s, n in of_suite.items() if run_of_suite[s] == n]
        partial = [f"`{s}` {run_of_suite[s]:,} of {n:,}" for s, n in of_suite.items() if run_of_suite[s] < n]
        lines += [f"**A partial run: {len(finished):,} of its {len(planned):,} planned episodes.** Episodes run "
                  "episode index first, so the cells of a suite have about the same n (given in every cell). "
                  + (f"Complete: {', '.join(f'`{s}`' for s in done)}. " if done else "")
                  + f"Partial: {', '.join(partial)}. {resume} runs the rest.", ""]
    if superseded:
        lines += [f"**{superseded:,} superseded episodes left out:** their lines are of an older policy or detector "
                  f"version than the plan's (retrained since they ran); {resume} runs them again.", ""]
    if unplanned:
        lines += [f"**{unplanned:,} episodes left out that the plan no longer has** (a policy or cell the suite "
                  "no longer names).", ""]
    from harness.policies import stale_policy

    skipped = set(plan_data.get("skipped_stale", []))
    for policy, why in plan_data.get("stale_policies", {}).items():
        if stale_policy(policy) is None:  # the plan is the run's, the policy may have been retrained since
            rows = ("its episodes were left out (`--skip-stale`)" if policy in skipped
                    else "the tables still hold its stale episodes")
            lines += [f"**Retrained since this run was planned:** {policy} was stale then and is current now; "
                      f"{rows}, and {resume} runs them with the retrained policy.", ""]
            continue
        left_out = " Its episodes were left out (`--skip-stale`) for a `--resume` once it is retrained." if policy in skipped else ""
        lines += [f"**Stale policy:** {why}.{left_out}", ""]
    if meta.get("scale") == "quick":
        lines += ["Quick scale: a few episodes per cell (n in every cell), so most intervals are wide and few "
                  "differences are significant; `--scale paper` runs 30 per cell.", ""]
    if (out / "ANALYSIS.md").is_file():  # written by people, kept when the tables are regenerated
        lines += ["What these tables say, and what was tried: [ANALYSIS.md](ANALYSIS.md).", ""]
    lines += [(out / "tables.md").read_text(), ""]
    lines += [f"![{p.stem}]({p.name})" for p in figures]
    (out / "README.md").write_text("\n".join(lines) + "\n")
    return out
