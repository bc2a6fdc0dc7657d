"""Run a suite's episodes in worker processes (or on Ray) with resumable results.

Results are appended, one JSON line per finished episode, to
``RUN_DIR/results.jsonl`` by the main process only (flush + fsync per line),
so a killed run loses at most the episodes in flight. A run stopped by Ctrl-C or SIGTERM writes
``timing.json`` and ``manifest.json`` all the same (marked ``stopped``); with worker processes it
lets the episodes running finish and keeps them (with one worker the episode running is lost). ``--resume`` skips
every episode whose id is already there, run by the same policy and
detector weights (their fingerprints are in each result); tables are computed from the
results file alone, so an interrupted-then-resumed run gives the same
tables as an uninterrupted one.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterator, Optional

from scenes.errors import UserError

from .episode import EpisodeJob, run_episode
from .suite import SuiteError, SuiteSpec, cell_scenario, expand_suite, load_suite

__all__ = ["plan_jobs", "plan_run", "remaining", "read_results", "ran_as_planned", "run_suite", "RunPlan", "RunError"]


class RunError(UserError, RuntimeError):
    """A run that cannot start (e.g. its folder holds another run)."""


def plan_jobs(suites: list[SuiteSpec], scale: str, detectors: Optional[list[str]] = None, policy: Optional[str] = None,
              log_dir: Optional[Path] = None, run_id: str = "run", log_sample: Optional[int] = None) -> list[EpisodeJob]:
    """Every episode of every suite, in a fixed order.

    :param detectors: replace each suite's detectors.
    :param policy: replace each suite's learned policies (baselines stay).
    :param log_sample: log only the first N episodes of each cell, policy and detector (None: all).
    """
    from detectors.registry import detector_version
    from harness.policies import policy_version

    jobs = []
    # weights fingerprints, hashed once per name (setdefault would hash again for every episode)
    versions = {pol: policy_version(pol) for suite in suites for pol in ([policy] if policy else suite.policies) + suite.baselines}
    det_versions = {det: detector_version(det) for suite in suites for det in (detectors or suite.detectors)}
    for suite in suites:
        dets = detectors or suite.detectors
        learned = [policy] if policy else suite.policies
        for ci, cell in enumerate(suite.cells):
            for pol in dict.fromkeys([*learned, *suite.baselines]):  # unique, in order
                version = versions[pol]
                for ep in range(suite.n_episodes(scale, pol, cell)):
                    spec = cell_scenario(suite, ci, ep)
                    for det in dets:
                        jobs.append(EpisodeJob(
                            id=f"{suite.name}/{cell.name}/{det}/{pol}/{ep}", suite=suite.name, cell=cell.name, detector=det,
                            policy=pol, episode=ep, seed=suite.seed * 1000 + ci * 100 + ep, scenario_json=spec.model_dump_json(),
                            max_steps=suite.max_steps, run_id=run_id, policy_version=version,
                            detector_version=det_versions[det], aim=cell.aim,
                            log_dir=str(log_dir) if log_dir and (log_sample is None or ep < log_sample) else None,
                        ))
    return jobs


def read_results(run_dir: Path | str) -> list[dict]:
    """Finished episodes; a torn last line (a killed writer) is ignored.

    An episode written twice (re-run after its policy was retrained) counts once, as its last line.
    """
    path = Path(run_dir) / "results.jsonl"
    if not path.is_file():
        return []
    out: dict[str, dict] = {}
    for line in path.read_text().splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue
        out.pop(record["id"], None)  # the last line of an id wins, in its own place in the order
        out[record["id"]] = record
    return list(out.values())


def ran_as_planned(record: dict, policy_version: str, detector_version: Optional[str]) -> bool:
    """Whether a result is of the weights its planned episode names: the same policy version and the
    same detector version (a policy or detector retrained since makes it superseded). A result written
    before detectors were fingerprinted counts as the current detector's."""
    return (record.get("policy_version", "") == policy_version
            and record.get("detector_version") in (None, detector_version))


def _mend_torn_tail(path: Path) -> None:
    """End the results file on a whole line before appending to it.

    A writer killed mid-line leaves a tail without its newline; the next result appended would
    be glued onto it, and both would be lost. A tail that is a whole record (killed just before its
    newline) gets its newline; anything else is cut off (that episode runs again).
    """
    if not path.is_file():
        return
    data = path.read_bytes()
    if not data or data.endswith(b"\n"):
        return
    cut = data.rfind(b"\n") + 1
    try:
        json.loads(data[cut:])
        whole = True
    except ValueError:
        whole = False
    with path.open("r+b") as f:
        if whole:
            f.seek(0, os.SEEK_END)
            f.write(b"\n")
        else:
            f.truncate(cut)
        f.flush()
        os.fsync(f.fileno())


def _drop_superseded(path: Path) -> None:
    """Rewrite the results file without the lines a later line of the same episode supersedes.

    A resumed run appends the episodes it runs again (their policy or detector was retrained), so a
    run resumed across many sessions would grow by every rerun; ``read_results`` reads only the last
    line of an episode, and this keeps only that line, each in its place. The new file is written beside
    the old one and moved over it, so a kill leaves one or the other whole; a file with a line that is
    not a record is left as it is.
    """
    if not path.is_file():
        return
    latest: dict[str, str] = {}
    lines = path.read_text().splitlines()
    for line in lines:
        try:
            episode_id = json.loads(line)["id"]
        except (ValueError, TypeError, KeyError):
            return
        latest.pop(episode_id, None)
        latest[episode_id] = line
    if len(latest) == len(lines):
        return
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w") as f:
        f.write("".join(line + "\n" for line in latest.values()))
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _append(path: Path, record: dict) -> None:
    with path.open("a") as f:
        f.write(json.dumps(record) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _local_pool(jobs: list[EpisodeJob], workers: int) -> Iterator[dict]:
    if workers <= 1:
        for job in jobs:
            yield run_episode(job)
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("forkserver"),
                               initializer=_ignore_sigint)
    futures = [pool.submit(run_episode, job) for job in jobs]
    failure, handed_on = None, set()
    try:
        for fut in as_completed(futures):
            if fut.exception() is not None:
                failure = fut.exception()
                break
            handed_on.add(fut)
            yield fut.result()
    except KeyboardInterrupt as stop:  # Ctrl-C, or SIGTERM (_sigterm_as_interrupt): stop as on a failure
        failure = stop
    finally:
        # on a failure (or a stop) queued episodes are cancelled, not run to be thrown away;
        # the ones already running finish, and their results are still handed on below
        pool.shutdown(wait=True, cancel_futures=True)
    if failure is not None:
        for fut in futures:
            if fut not in handed_on and fut.done() and not fut.cancelled() and fut.exception() is None:
                yield fut.result()
        raise failure


def _ignore_sigint() -> None:
    """In a worker: Ctrl-C reaches the whole process group, and the main process alone decides (it
    lets the episodes running finish, and keeps them)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _ray_pool(jobs: list[EpisodeJob], workers: int) -> Iterator[dict]:
    import ray
    from ray.util import ActorPool

    if not ray.is_initialized():
        ray.init(address=os.environ.get("RAY_ADDRESS") or None, num_cpus=None if os.environ.get("RAY_ADDRESS") else workers,
                 include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)

    @ray.remote(num_cpus=1)
    class Worker:  # keeps its SAPIEN scene between episodes
        def run(self, job):
            return run_episode(job)

    pool = ActorPool([Worker.remote() for _ in range(max(workers, 1))])
    yield from pool.map_unordered(lambda actor, job: actor.run.remote(job), jobs)


@dataclass
class RunPlan:
    """What a run (or a resumed one) will do: every planned episode, and those still to run."""

    suite: SuiteSpec
    members: list[SuiteSpec]
    """the suite, or the suites a composite one (``paper``) names"""
    meta: dict
    """what identifies the run in ``run.json``: a resumed run must match it"""
    jobs: list[EpisodeJob]
    todo: list[EpisodeJob]
    """not yet run by the current weights, episode index first"""
    skipped: list[EpisodeJob]
    """left out with ``skip_stale``"""
    stale: dict[str, str]
    """stale policy -> why"""
    previous: dict[str, dict]
    """the run's recorded results by episode id (the last line of each)"""


def plan_run(suite_name: str, scale: str = "quick", out: Path | str = "runs/run", detectors: Optional[list[str]] = None,
             policy: Optional[str] = None, executor: str = "local", resume: bool = False, log_episodes: bool = True,
             log_sample: Optional[int] = None, skip_stale: bool = False) -> RunPlan:
    """Check a run's arguments and plan it, writing nothing (the parameters are :func:`run_suite`'s)."""
    if log_sample is not None and log_sample < 0:
        raise SuiteError(f"--log-sample must be 0 or more, got {log_sample}")
    if scale not in ("quick", "paper"):
        raise SuiteError(f"--scale must be 'quick' or 'paper', got {scale!r}")
    if executor not in ("local", "ray"):
        raise SuiteError(f"--executor must be 'local' or 'ray', got {executor!r}")
    suite = load_suite(suite_name)
    if detectors:
        from detectors.registry import get_entry

        for d in detectors:
            get_entry(d)
    if policy:
        from harness.policies import POLICY_NAMES

        if policy not in POLICY_NAMES and not policy.startswith("dqn:"):
            from harness.policies import make_policy

            make_policy(policy)  # raises with the known names
    run_dir = Path(out)
    results_path = run_dir / "results.jsonl"
    meta_path = run_dir / "run.json"
    meta = {"suite": suite.name, "scale": scale, "detectors": detectors, "policy": policy}
    if results_path.exists() and not resume:
        raise RunError(f"{run_dir} already holds a run: pass --resume to continue it, or choose another --out")
    if resume and meta_path.is_file():
        old = json.loads(meta_path.read_text())
        if {k: old.get(k) for k in meta} != meta:
            raise RunError(f"--resume: {run_dir} holds a different run ({old}); not mixing it with {meta}")
    members = expand_suite(suite)
    log_dir = run_dir / "episodes" if log_episodes else None
    jobs = plan_jobs(members, scale, detectors, policy, log_dir=log_dir, run_id=run_dir.name, log_sample=log_sample)
    previous = {r["id"]: r for r in read_results(run_dir)}
    # done: the same episode by the same weights; a policy or detector retrained since has its episodes run again
    todo = [j for j in jobs if not (j.id in previous and ran_as_planned(previous[j.id], j.policy_version, j.detector_version))]
    # episode 0 of every cell, policy and detector first, then episode 1, ...: a run stopped part way
    # (a paper-scale run spans sessions) leaves the cells of each suite at about the same n, not some
    # cells full and others empty (a suite with more episodes than the others finishes last)
    todo.sort(key=lambda j: j.episode)  # stable: the plan's order within each episode index
    from harness.policies import stale_policy

    # a policy trained against other detector weights than the shipped ones: said here and in the report
    stale = {p: why for p in sorted({j.policy for j in jobs}) if (why := stale_policy(p))}
    for why in stale.values():
        print(f"warning: {why}", file=sys.stderr)
    skipped = [j for j in todo if j.policy in stale] if skip_stale else []
    if skipped:
        todo = [j for j in todo if j.policy not in stale]
        print(f"--skip-stale: {len(skipped)} episodes of {', '.join(sorted({j.policy for j in skipped}))} left for a "
              "--resume once they are retrained", file=sys.stderr)
    return RunPlan(suite, members, meta, jobs, todo, skipped, stale, previous)


def remaining(plan: RunPlan, workers: int = 1) -> tuple[list[dict], Optional[float]]:
    """What a plan has left to run, by suite, policy and detector, with a time estimate.

    An episode's time is guessed from the run's own recorded ones (``wall_s``: the same suite and
    policy, else the same suite, else any); they were measured beside the run's other workers, so
    the total is divided by ``workers``.

    :returns: rows ``{suite, policy, detector, to_run, again, planned}`` (``again``: episodes recorded
        by other weights or another baseline revision) and the estimated seconds (None: nothing recorded).
    """
    from collections import defaultdict

    times: dict[tuple, list[float]] = defaultdict(list)
    for r in plan.previous.values():
        if "wall_s" in r:
            for key in ((r["suite"], r["policy"]), (r["suite"],), ()):
                times[key].append(float(r["wall_s"]))
    planned = defaultdict(int)
    for j in plan.jobs:
        planned[(j.suite, j.policy, j.detector)] += 1
    rows: dict[tuple, dict] = {}
    seconds = 0.0
    for j in plan.todo:
        key = (j.suite, j.policy, j.detector)
        row = rows.setdefault(key, {"suite": j.suite, "policy": j.policy, "detector": j.detector, "to_run": 0, "again": 0,
                                    "planned": planned[key]})
        row["to_run"] += 1
        row["again"] += j.id in plan.previous
        known = times.get((j.suite, j.policy)) or times.get((j.suite,)) or times.get(())
        seconds += sum(known) / len(known) if known else 0.0
    order = {key: i for i, key in enumerate(planned)}  # the plan's order: suite, cell, policy, detector
    return sorted(rows.values(), key=lambda r: order[(r["suite"], r["policy"], r["detector"])]), \
        (seconds / workers if times else None)


def run_suite(suite_name: str, scale: str = "quick", out: Path | str = "runs/run", detectors: Optional[list[str]] = None,
              policy: Optional[str] = None, workers: int = 1, executor: str = "local", resume: bool = False,
              log_episodes: bool = True, log_sample: Optional[int] = None, skip_stale: bool = False) -> Path:
    """Run (or resume) a suite; returns the run folder.

    :param log_episodes: write an MCAP and a Rerun file per episode under ``RUN_DIR/episodes``.
    :param log_sample: with ``log_episodes``, only for the first N episodes of each cell, policy and
        detector (a paper-scale run's logs would be gigabytes; its results file holds every episode).
    :param skip_stale: leave out the episodes of stale policies (trained against other detector
        weights than the shipped ones), for a ``resume`` once they are retrained: a run that spans
        sessions spends nothing on results it would throw away.
    """
    plan = plan_run(suite_name, scale, out, detectors, policy, executor, resume, log_episodes, log_sample, skip_stale)
    suite, members, meta, jobs, todo, skipped, stale = (plan.suite, plan.members, plan.meta, plan.jobs, plan.todo,
                                                         plan.skipped, plan.stale)
    run_dir = Path(out)
    results_path = run_dir / "results.jsonl"
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "run.json").write_text(json.dumps(meta, indent=2))
    (run_dir / "plan.json").write_text(json.dumps({"suites": [s.name for s in members], "episodes": len(jobs),
                                                   "stale_policies": stale,
                                                   "skipped_stale": sorted({j.policy for j in skipped}),
                                                   "tables": {s.name: s.table for s in members},
                                                   "primary": {s.name: policy or s.primary_policy for s in members},
                                                   "jobs": [asdict(j) | {"scenario_json": None} for j in jobs]}, indent=1))
    _mend_torn_tail(results_path)
    _drop_superseded(results_path)
    t0 = time.time()
    stream = _local_pool(todo, workers) if executor == "local" else _ray_pool(todo, workers)
    from tqdm import tqdm

    from harness.manifest import write_manifest

    bar = tqdm(total=len(jobs) - len(skipped), initial=len(jobs) - len(skipped) - len(todo), desc=f"{suite.name} ({scale})", unit="episode")
    finished, stopped = 0, None
    try:
        with _sigterm_as_interrupt():
            for result in stream:
                _append(results_path, result)
                finished += 1
                bar.set_postfix_str(f"{result['suite']}/{result['cell']} {result['policy']}", refresh=False)  # drawn by update()
                bar.update(1)
    except BaseException as e:  # a run stopped part-way still records what it ran, and how long it took
        stopped = type(e).__name__
        raise
    finally:
        bar.close()
        _drop_superseded(results_path)  # the reruns just appended supersede older lines: keep the file tidy
        timing = {"seconds": round(time.time() - t0, 1), "episodes_run": finished, "episodes_total": len(jobs),
                  "episodes_skipped_stale": len(skipped),
                  "workers": workers, "executor": executor}
        if stopped:
            timing |= {"stopped": stopped, "episodes_left": len(todo) - finished}
        (run_dir / "timing.json").write_text(json.dumps(timing, indent=2))
        write_manifest(run_dir, config={**meta, "suites": [m.model_dump() for m in members]},
                       seeds=sorted({j.seed for j in jobs}), timings=timing)
    return run_dir


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM (``kill``, a scheduler's stop) stops the run as Ctrl-C does (:func:`_local_pool` lets
    the episodes running finish), and the timing and manifest are written. Only the main thread can set it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
