"""Paper Tables 1-4 (and the cross-domain table) from a run's results file.

Every cell shows mean ± std with a 95% bootstrap confidence interval
(``scipy.stats.bootstrap``, percentile method, fixed random state), the
number of episodes and seeds behind it, baseline rows, and the paper's
published figure as the reference column. Goals from the issue tracker
are checked and a shortfall is written into the table, never tuned away.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .suite import BASELINES

__all__ = ["Stat", "stat", "stat_across_seeds", "diff_ci", "seed_of", "seed_groups", "Table", "build_tables", "write_tables", "PAPER", "PREMISE_GROUPS", "premise_group", "premise_summary", "behaviour"]

PAPER = yaml.safe_load((Path(__file__).resolve().parent / "paper_reference.yaml").read_text())
GOALS = PAPER["goals"]  # the goal each table's note checks, beside the paper's numbers


@dataclass
class Stat:
    mean: float
    std: float
    lo: float
    hi: float
    n: int
    seeds: int

    def fmt(self, digits: int = 3, pct: bool = False) -> str:
        if self.n == 0:
            return "–"
        k = 100.0 if pct else 1.0
        unit = "%" if pct else ""
        d = 0 if pct else digits
        f = lambda v: f"{v * k:.{d}f}{unit}"  # noqa: E731
        if self.n == 1:  # one value has no spread and no interval: "[x, x]" would read as certainty
            return f"{f(self.mean)} (n=1)"
        return f"{f(self.mean)} ± {f(self.std)} [{f(self.lo)}, {f(self.hi)}] (n={self.n})"


def stat(values, seeds=None) -> Stat:
    """Mean, std and a 95% percentile-bootstrap interval of the mean."""
    x = np.asarray(list(values), float)
    n = len(x)
    if n == 0:
        return Stat(math.nan, math.nan, math.nan, math.nan, 0, 0)
    mean, std = float(x.mean()), float(x.std(ddof=1)) if n > 1 else 0.0
    if n > 1 and np.ptp(x) > 0:
        from scipy.stats import bootstrap

        res = bootstrap((x,), np.mean, confidence_level=0.95, n_resamples=2000, method="percentile", random_state=0)
        lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    else:
        lo = hi = mean
    return Stat(mean, std, lo, hi, n, len(set(seeds)) if seeds is not None else n)


SEED_SUFFIX = re.compile(r"^(?P<base>.+)-seed(?P<k>\d+)$")


def seed_of(policy: str) -> tuple[str, int]:
    """``dqn-seed2`` -> ``("dqn", 2)``; a policy without the suffix is seed 0 of itself."""
    m = SEED_SUFFIX.match(policy)
    return (m["base"], int(m["k"])) if m else (policy, 0)


def seed_groups(pols: list[str]) -> dict[str, list[str]]:
    """Label ``"dqn (3 seeds)"`` -> its member policies, for every learned policy run with more than one seed."""
    groups: dict[str, list[str]] = {}
    for p in pols:
        if p not in BASELINES:
            groups.setdefault(seed_of(p)[0], []).append(p)
    return {f"{base} ({len(members)} seeds)": sorted(members, key=lambda m: seed_of(m)[1])
            for base, members in groups.items() if len(members) > 1}


def stat_across_seeds(per_seed: list[list[float]], n_resamples: int = 2000) -> Stat:
    """Mean over seeds of each seed's mean, the std of those means, and a 95% hierarchical-bootstrap interval.

    Each resample draws seeds with replacement, then episodes with replacement within each drawn
    seed (two-level bootstrap), so the interval carries both seed-to-seed and episode-to-episode spread.
    """
    per_seed = [np.asarray(v, float) for v in per_seed if len(v)]
    if not per_seed:
        return Stat(math.nan, math.nan, math.nan, math.nan, 0, 0)
    means = np.array([v.mean() for v in per_seed])
    rng = np.random.default_rng(0)
    k = len(per_seed)
    boots = np.empty(n_resamples)
    for b in range(n_resamples):
        picks = rng.integers(k, size=k)
        boots[b] = np.mean([per_seed[i][rng.integers(len(per_seed[i]), size=len(per_seed[i]))].mean() for i in picks])
    lo, hi = np.percentile(boots, [2.5, 97.5])
    return Stat(float(means.mean()), float(means.std(ddof=1)) if k > 1 else 0.0, float(lo), float(hi),
                int(sum(len(v) for v in per_seed)), k)


def diff_ci(a: dict, b: dict, digits: int = 3, pct: bool = False) -> str:
    """Mean of ``a`` minus mean of ``b`` with a 95% percentile-bootstrap interval of the difference.

    ``a`` and ``b`` map episode index -> value. Episodes with one index share a scenario across
    policies, so where both cover the same episodes the bootstrap resamples them in pairs; otherwise
    each side is resampled on its own. A ``*`` marks an interval that excludes 0. With fewer than two
    pairs (paired) or two episodes on a side (unpaired) there is no interval, only the difference.
    """
    if not a or not b:
        return "–"
    k, unit, d_ = (100.0, " pp", 0) if pct else (1.0, "", digits)
    f = lambda v: f"{round(v * k, d_) + 0.0:+.{d_}f}"  # noqa: E731 - "+ 0.0": no "-0.000"
    paired = set(a) == set(b)
    if (len(a) < 2) if paired else (min(len(a), len(b)) < 2):
        delta = float(np.mean(list(a.values())) - np.mean(list(b.values())))
        return f"{f(delta)}{unit} (no interval: n={len(a)}/{len(b)})"
    rng = np.random.default_rng(0)
    n_resamples = 2000
    if paired:
        keys = sorted(a)
        d = np.array([a[k] - b[k] for k in keys], float)
        delta = float(d.mean())
        boots = d[rng.integers(len(d), size=(n_resamples, len(d)))].mean(axis=1)
        how = "paired"
    else:
        x, y = np.array(list(a.values()), float), np.array(list(b.values()), float)
        delta = float(x.mean() - y.mean())
        boots = (x[rng.integers(len(x), size=(n_resamples, len(x)))].mean(axis=1)
                 - y[rng.integers(len(y), size=(n_resamples, len(y)))].mean(axis=1))
        how = "unpaired"
    lo, hi = np.percentile(boots, [2.5, 97.5])
    star = "*" if lo > 0 or hi < 0 else ""
    return f"{f(delta)}{unit} [{f(lo)}, {f(hi)}]{star} ({how}, n={len(a)}/{len(b)})"


@dataclass
class Table:
    key: str
    title: str
    header: list[str]
    rows: list[list[str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def markdown(self) -> str:
        out = io.StringIO()
        out.write(f"### {self.title}\n\n")
        out.write("| " + " | ".join(self.header) + " |\n")
        out.write("|" + "---|" * len(self.header) + "\n")
        for r in self.rows:
            out.write("| " + " | ".join(r) + " |\n")
        for n in self.notes:
            out.write(f"\n{n}\n")
        return out.getvalue()

    def csv(self) -> str:
        out = io.StringIO()
        w = csv.writer(out)
        w.writerow(self.header)
        w.writerows(self.rows)
        return out.getvalue()

    def latex(self) -> str:
        esc = lambda s: str(s).replace("%", r"\%").replace("±", r"$\pm$").replace("_", r"\_").replace("&", r"\&")  # noqa: E731
        lines = [r"\begin{table}[t]", r"\centering", rf"\caption{{{esc(self.title)}}}", r"\begin{tabular}{" + "l" * len(self.header) + "}",
                 r"\toprule", " & ".join(esc(h) for h in self.header) + r" \\", r"\midrule"]
        lines += [" & ".join(esc(c) for c in r) + r" \\" for r in self.rows]
        lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
        return "\n".join(lines) + "\n"


def _by(results, **kw):
    return sorted((r for r in results if all(r.get(k) == v for k, v in kw.items())), key=lambda r: r["id"])


def _policies(results, suite):
    """Learned policies in the order they appear (each seed group's row after its last seed), then the
    baselines in :data:`BASELINES` order."""
    order = []
    for r in results:
        if r["suite"] == suite and r["policy"] not in order:
            order.append(r["policy"])
    learned = [p for p in order if p not in BASELINES]
    for label, members in seed_groups(learned).items():
        learned.insert(max(learned.index(m) for m in members) + 1, label)
    return learned + [p for p in BASELINES if p in order]


def _members(policy: str, pols: list[str]) -> list[str]:
    """The policies behind a column: a seed group's seeds, or the policy itself."""
    return seed_groups([p for p in pols if p not in BASELINES and "seeds)" not in p]).get(policy, [policy])


def _pstat(res, policy: str, pols: list[str], value, **kw) -> Stat:
    """``value(r)`` over ``policy``'s episodes matching ``kw``; a seed group's across its seeds."""
    members = _members(policy, pols)
    if len(members) == 1:
        sel = _by(res, policy=policy, **kw)
        return stat([value(r) for r in sel], [r["seed"] for r in sel])
    return stat_across_seeds([[value(r) for r in _by(res, policy=m, **kw)] for m in members])


def _per_episode(res, policy: str, pols: list[str], value, **kw) -> dict:
    """(cell, detector, episode index) -> ``value``, averaged over a seed group's seeds (they share each episode's scenario)."""
    acc: dict = {}
    for m in _members(policy, pols):
        for r in _by(res, policy=m, **kw):
            acc.setdefault((r["cell"], r.get("detector"), r["episode"]), []).append(value(r))
    return {k: float(np.mean(v)) for k, v in acc.items()}


def _versus(res, main: str | None, pols: list[str], value, pct: bool = False, digits: int = 3, **kw) -> list[str]:
    """``main`` minus servo and minus oracle (bootstrap CI of the difference), where both were run."""
    out = []
    for base in ("servo", "oracle"):
        if base in pols:
            out.append(diff_ci(_per_episode(res, main, pols, value, **kw), _per_episode(res, base, pols, value, **kw),
                               digits=digits, pct=pct) if main else "–")
    return out


def _versus_header(main: str | None, pols: list[str], what: str) -> list[str]:
    return [f"{what}: {main or 'learned'} − {b} [95% CI]" for b in ("servo", "oracle") if b in pols]


_SIGNIFICANCE_NOTE = ("Differences: mean of the first policy minus the baseline, 95% percentile-bootstrap CI "
                      "(paired by episode where both ran the same scenarios); * marks a CI that excludes 0.")


def _primary(pols: list[str], named: str | None = None) -> str | None:
    """The policy a table's goal is checked on.

    ``named`` (the suite's ``primary_policy``, or the run's ``--policy``) if it was run;
    otherwise ``dqn``, else the learned policy the run was given (``dqn:PATH``), never an
    ablation or a baseline. None when that policy is not in the results ("not evaluated").
    """
    if named is not None:
        return named if named in pols else None
    learned = [p for p in pols if p not in BASELINES and "-no-" not in p]
    groups = [p for p in learned if p.startswith("dqn (") and p.endswith("seeds)")]
    if groups:  # judge the full model across its seeds
        return groups[0]
    return "dqn" if "dqn" in learned else (learned[0] if learned else None)


def _goal(text: str, primary: str | None, short: list[str], sep: str = ", ") -> str:
    if primary is None:
        return f"Goal: {text}: not evaluated (no learned policy in this run)."
    return f"Goal: {text}. " + ("**Falls short:** " + sep.join(short) + "." if short else "Met.")


def _cells(results, suite):
    order = []
    for r in sorted((r for r in results if r["suite"] == suite), key=lambda r: r["id"]):
        if r["cell"] not in order:
            order.append(r["cell"])
    return order


def table1(results, suite: str = "confidence", primary: str | None = None) -> Table | None:
    res = [r for r in results if r["suite"] == suite]
    if not res:
        return None
    pols = _policies(res, suite)
    main = _primary(pols, primary)
    header = (["detector", "alone (first frame)"] + [f"+ {p} (last 20 steps)" for p in pols]
              + [f"gain with {main or 'a learned policy'}"] + _versus_header(main, pols, "confidence") + ["paper alone", "paper + method"])
    t = Table("table1", "Table 1: detection confidence, detector alone vs detector + policy (mean ± std [95% CI] (n))", header)
    gains, shortfalls = [], []
    dets = sorted({r["detector"] for r in res})  # a fixed order, whichever worker finished first
    for det in dets:
        rows = _by(res, detector=det)
        eps = {r["episode"]: r for r in rows if r["policy"] == pols[0]}
        alone = stat([r["first_conf"] for r in eps.values()], [r["seed"] for r in eps.values()])
        cells = [det, alone.fmt()]
        main_stat = None
        for p in pols:
            s = _pstat(res, p, pols, lambda r: r["final_conf"], detector=det)
            cells.append(s.fmt())
            if p == main:
                main_stat = s
        if main_stat is not None and main_stat.n and alone.mean > 0:
            g = (main_stat.mean - alone.mean) / alone.mean * 100
            gains.append(g)
            cells.append(f"{g:+.1f}%")
            if main_stat.mean < GOALS["table1_confidence"]:
                shortfalls.append(f"{det} + {main} reaches {main_stat.mean:.3f} < {GOALS['table1_confidence']}")
        else:
            cells.append("–")
        cells += _versus(res, main, pols, lambda r: r["final_conf"], detector=det)
        ref = PAPER["table1"].get(PAPER["table1_match"].get(det, ""), None)
        cells += [f"{ref['alone'][0]:.3f} ± {ref['alone'][1]:.3f}", f"{ref['policy'][0]:.3f} ± {ref['policy'][1]:.3f}"] if ref else ["–", "–"]
        t.rows.append(cells)
    if gains:
        t.notes.append(f"Average gain with {main}: {np.mean(gains):+.1f}% (paper: +{PAPER['table1']['average_improvement_pct']:.1f}%).")
    t.notes.append(_SIGNIFICANCE_NOTE)
    t.notes.append(_goal(f"every detector + {main or 'policy'} at mean confidence {GOALS['table1_confidence']} or more", main, shortfalls, "; "))
    return t


def _reward_table(results, suite, key, title, ref_key, primary=None) -> Table | None:
    goal = GOALS["table2_R_total"]
    res = [r for r in results if r["suite"] == suite]
    if not res:
        return None
    pols = _policies(res, suite)
    main = _primary(pols, primary)
    header = (["scene"] + [f"{p}: R_total" for p in pols] + [f"{main or 'learned policy'} success"]
              + _versus_header(main, pols, "R_total") + ["paper R_total"])
    t = Table(key, title, header)
    short = []
    for cell in _cells(res, suite):
        row = [cell]
        for p in pols:
            s = _pstat(res, p, pols, lambda r: r["R_total"], cell=cell)
            row.append(s.fmt(1))
            if p == main and s.n and s.mean < goal:
                short.append(f"{cell} {s.mean:.1f}")
        ok = _pstat(res, main, pols, lambda r: float(r["success"]), cell=cell) if main else None
        row.append(ok.fmt(pct=True) if ok is not None and ok.n else "–")
        row += _versus(res, main, pols, lambda r: r["R_total"], digits=1, cell=cell)
        ref = PAPER[ref_key].get(cell)
        row.append(f"{ref[0]:.3f} ± {ref[1]:.3f}" if ref else "–")
        t.rows.append(row)
    t.notes.append(_goal(f"{main or 'the learned policy'} R_total at least {goal:.0f} in every row", main, short))
    t.notes.append("R_total = sum of clipped step rewards + (300 - s_t) on success; about 300 is the maximum. " + _SIGNIFICANCE_NOTE)
    return t


def table3(results, suite: str = "false-target", primary: str | None = None) -> Table | None:
    res = [r for r in results if r["suite"] == suite]
    if not res:
        return None
    pols = _policies(res, suite)
    main = _primary(pols, primary)
    who = main or "learned policy"
    header = ["false target"] + [f"{p}: judged false" for p in pols] + [f"{who}: taken for a vehicle at the start", f"{who}: judged false at step (median)", "paper"]
    t = Table("table3", "Table 3: false targets (judged false = the decoy in view and no vehicle box of 0.5+ on it in the last 20 steps)", header)
    short = []
    for cell in _cells(res, suite):
        row = [cell]
        for p in pols:
            sel = [r for m in _members(p, pols) for r in _by(res, cell=cell, policy=m)]
            k = sum(bool(r.get("judged_false")) for r in sel)
            row.append(f"{'Yes' if sel and k == len(sel) else 'No'} ({k}/{len(sel)})")
            if p == main and sel and k < len(sel):
                short.append(cell)
        sel = [r for m in (_members(main, pols) if main else []) for r in _by(res, cell=cell, policy=m)]
        row.append(f"{sum(bool(r.get('mistaken_at_start')) for r in sel)}/{len(sel)}")
        steps = [r["judged_false_step"] for r in sel if r.get("judged_false_step") is not None]
        row.append(f"{np.median(steps):.0f}" if steps else "–")
        row.append(PAPER["table3"].get(cell, "–"))
        t.rows.append(row)
    t.notes.append(_goal(f"both decoys judged false by {who}", main, short))
    return t


def table4(results, suite: str = "ablation", primary: str | None = None) -> Table | None:
    res = [r for r in results if r["suite"] == suite]
    if not res:
        return None
    pols = _policies(res, suite)
    main = _primary(pols, primary)
    cells = _cells(res, suite)
    header = ["policy"] + [f"{c}: success" for c in cells]
    t = Table("table4", "Table 4: ablations, success rate (confidence > 0.9 for 20 consecutive actions)", header)
    short = []
    for p in pols:
        row = [p]
        for c in cells:
            s = _pstat(res, p, pols, lambda r: float(r["success"]), cell=c)
            row.append(s.fmt(pct=True))
            if p == main and s.n and s.mean < GOALS["table4_success"]:
                short.append(f"{c} {s.mean * 100:.0f}%")
        t.rows.append(row)
    for base in ("servo", "oracle"):
        if main and base in pols:
            t.rows.append([f"{main} − {base} [95% CI]"] + [
                diff_ci(_per_episode(res, main, pols, lambda r: float(r["success"]), cell=c),
                        _per_episode(res, base, pols, lambda r: float(r["success"]), cell=c), pct=True) for c in cells])
    ref = PAPER["table4"]["full_model"]
    t.rows.append(["paper, full model"] + [f"{ref[c] * 100:.0f}%" if c in ref else "–" for c in cells])
    t.notes.append(_goal(f"the full model ({main or 'dqn'}) at {GOALS['table4_success']:.0%} success or more in every scene", main, short))
    t.notes.append("The paper's ablation rows lost their check marks in our copy: compare the full model and the ordering only. "
                   + _SIGNIFICANCE_NOTE)
    return t


def cross_domain(results, suite: str = "cross-domain", primary: str | None = None) -> Table | None:
    """Final confidence and success per domain for every policy, then each other learned policy (the
    daylight-only one) minus the primary (all-conditions) one, paired by episode: what training in
    daylight alone costs, or gains, in each domain."""
    res = [r for r in results if r["suite"] == suite]
    if not res:
        return None
    pols = _policies(res, suite)
    main = _primary(pols, primary)
    others = [p for p in pols if p not in BASELINES and p != main and "seeds)" not in p] if main else []
    conf, success = (lambda r: r["final_conf"]), (lambda r: float(r["success"]))
    header = (["domain"] + [f"{p}: final confidence" for p in pols] + [f"{p}: success" for p in pols]
              + [f"{what}: {o} − {main} [95% CI]" for what in ("final confidence", "success") for o in others])
    t = Table("cross_domain", "Cross-domain: daylight vs night, fog and snow", header)
    for c in _cells(res, suite):
        row = [c]
        row += [_pstat(res, p, pols, conf, cell=c).fmt() for p in pols]
        row += [_pstat(res, p, pols, success, cell=c).fmt(pct=True) for p in pols]
        row += [diff_ci(_per_episode(res, o, pols, value, cell=c), _per_episode(res, main, pols, value, cell=c), pct=pct)
                for value, pct in ((conf, False), (success, True)) for o in others]
        t.rows.append(row)
    if others:
        t.notes.append(_SIGNIFICANCE_NOTE.replace("the baseline", f"{main}"))
    return t


#: the premise table's scene groups: (label, lighting, weather presets)
PREMISE_GROUPS = (
    ("daylight: clear, overcast, rain", "day", ("clear", "overcast", "rain")),
    ("day, fog", "day", ("fog",)),
    ("day, snow", "day", ("snow",)),
    ("dusk, any weather", "dusk", None),
    ("night, any weather", "night", None),
)


def attempts(results, suite: str = "attempts", primary: str | None = None) -> Table | None:
    """The primary policy against its variants (results/ANALYSIS.md's attempts): R_total and success per scene.

    One row per scene and one for every scene pooled; a column per policy ("R_total (success)"),
    then each variant and baseline minus the primary policy, paired by episode (they share
    scenarios), so an attempt's effect comes with its significance.
    """
    res = [r for r in results if r["suite"] == suite]
    if not res:
        return None
    pols = _policies(res, suite)
    main = _primary(pols, primary)
    others = [p for p in pols if p != main]
    header = (["scene"] + [f"{p}: R_total (success)" for p in pols]
              + [f"R_total: {p} − {main} [95% CI]" for p in others if main])
    t = Table("attempts", f"Attempts: {main or 'the learned policy'} against its variants, R_total (success rate)", header)
    total = lambda r: r["R_total"]  # noqa: E731
    for cell in [*_cells(res, suite), None]:
        kw = {"cell": cell} if cell is not None else {}
        row = ["all scenes" if cell is None else cell]
        for p in pols:
            s, ok = _pstat(res, p, pols, total, **kw), _pstat(res, p, pols, lambda r: float(r["success"]), **kw)
            row.append(f"{s.fmt(1)} ({ok.mean * 100:.0f}%)" if s.n else "–")
        if main:  # over all scenes when cell is None: an episode is (scene, detector, index)
            row += [diff_ci(_per_episode(res, p, pols, total, **kw), _per_episode(res, main, pols, total, **kw), digits=1)
                    for p in others]
        t.rows.append(row)
    t.notes.append("R_total under PTZ-v0's reward (r_thres 0.6) for every policy, whatever it was trained with. "
                   + _SIGNIFICANCE_NOTE.replace("the first policy minus the baseline", "the named policy minus " + (main or "the primary")))
    return t


def premise_group(conditions: dict) -> str | None:
    """The :data:`PREMISE_GROUPS` label of an episode's conditions."""
    for label, lighting, weathers in PREMISE_GROUPS:
        if conditions.get("lighting") == lighting and (weathers is None or conditions.get("weather") in weathers):
            return label
    return None


def _premise_key(r: dict) -> tuple[str | None, str]:
    """An episode's (scene group, target kind): what the premise table and summary group by."""
    return premise_group(r["conditions"]), "driving" if r["conditions"]["route"] == "drive" else "static"


def rate(successes: int, n: int) -> str:
    """A success rate with its 95% Wilson interval (exact enough at n = 1-30, never outside 0-100%)."""
    if n == 0:
        return "–"
    from scipy.stats import binomtest

    ci = binomtest(successes, n).proportion_ci(confidence_level=0.95, method="wilson")
    return f"{successes / n:.0%} [{ci.low:.0%}, {ci.high:.0%}] ({successes}/{n})"


def median_ci(values) -> str:
    """Median with a 95% percentile-bootstrap interval."""
    x = np.asarray(list(values), float)
    if len(x) == 0:
        return "–"
    med = float(np.median(x))
    if len(x) > 1 and np.ptp(x) > 0:
        from scipy.stats import bootstrap

        res = bootstrap((x,), np.median, confidence_level=0.95, n_resamples=2000, method="percentile", random_state=0)
        return f"{med:.3f} [{res.confidence_interval.low:.3f}, {res.confidence_interval.high:.3f}] (n={len(x)})"
    return f"{med:.3f} (n={len(x)})"


def premise(results, suite: str = "premise", primary: str | None = None) -> Table | None:
    """Does perfect steering make the detector sure? Per detector, scene group and target kind.

    Held confidence is the mean over an episode's last 20 steps, summarised by its median over
    episodes; success is the env's rule (confidence > 0.9 for 20 consecutive actions).
    """
    res = [r for r in results if r["suite"] == suite and "conditions" in r]
    if not res:
        return None
    pols = _policies(res, suite)
    main = primary if primary in pols else ("oracle" if "oracle" in pols else pols[0])
    header = ["detector", "scenes", "targets", "first frame (median)"]
    for p in pols:
        header += [f"{p}: held confidence (median)", f"{p}: success", f"{p}: actions to success (median)"]
    t = Table("premise", "Premise: detector confidence once the camera steers (held = mean of the last 20 steps)", header)
    short = []
    goal = GOALS["premise"]
    for det in sorted({r["detector"] for r in res}):
        for label, _, _ in PREMISE_GROUPS:
            for kind in ("static", "driving"):
                sel = [r for r in res if r["detector"] == det and _premise_key(r) == (label, kind)]
                if not sel:
                    continue
                first = [r["first_conf"] for r in sel if r["policy"] == pols[0]]
                row = [det, label, kind, median_ci(first)]
                for p in pols:
                    eps = [r for r in sel if r["policy"] == p]
                    wins = [r["steps"] for r in eps if r["success"]]
                    row += [median_ci(r["final_conf"] for r in eps), rate(len(wins), len(eps)),
                            f"{np.median(wins):.0f}" if wins else "–"]
                    if p == main and label == PREMISE_GROUPS[0][0] and eps:
                        held = float(np.median([r["final_conf"] for r in eps]))
                        need = goal["success_static"] if kind == "static" else goal["success_driving"]
                        if held < goal["held_confidence"]:
                            short.append(f"{det} {kind} held {held:.3f} < {goal['held_confidence']}")
                        if len(wins) / len(eps) < need:
                            short.append(f"{det} {kind} success {len(wins) / len(eps):.0%} < {need:.0%}")
                t.rows.append(row)
    t.notes.append(_goal(f"in daylight (clear, overcast, rain), {main} holds median confidence {goal['held_confidence']} "
                         f"or more and succeeds in {goal['success_static']:.0%} of static and {goal['success_driving']:.0%} "
                         "of driving episodes, for every detector", main, short, "; "))
    t.notes.append(f"`{main}` steers by the ground-truth box (privileged information): it is the upper bound, not a method. "
                   "Success CIs are Wilson intervals; medians carry percentile-bootstrap intervals.")
    return t


def premise_summary(results, suite: str = "premise", policy: str = "oracle") -> dict:
    """Per detector, scene group and target kind: ``policy``'s median held confidence and successes (for model cards)."""
    out: dict = {}
    for r in results:
        if r["suite"] != suite or r["policy"] != policy or "conditions" not in r:
            continue
        group, kind = _premise_key(r)
        out.setdefault(r["detector"], {}).setdefault(f"{group}, {kind}", []).append(r)
    return {det: {key: {"held_confidence_median": round(float(np.median([r["final_conf"] for r in eps])), 4),
                        "successes": sum(bool(r["success"]) for r in eps), "episodes": len(eps)}
                  for key, eps in sorted(groups.items())}
            for det, groups in sorted(out.items())}


def smoke(results, suite: str = "smoke", primary: str | None = None) -> Table | None:
    res = [r for r in results if r["suite"] == suite]
    if not res:
        return None
    t = Table("smoke", "Smoke run", ["policy", "steps", "final confidence", "R_total"])
    for p in _policies(res, suite):
        sel = _by(res, policy=p)
        t.rows.append([p, str(sum(r["steps"] for r in sel)), stat([r["final_conf"] for r in sel]).fmt(), stat([r["R_total"] for r in sel]).fmt(1)])
    return t


def behaviour(results) -> Table | None:
    """What each policy did, per suite: action shares, episodes spent on ``stay`` alone, and the reward terms.

    Reads ``action_trace`` and the reward-term means each episode result carries (results written
    before they were recorded are skipped).
    """
    from harness.env import ACTION_NAMES

    res = [r for r in results if "action_trace" in r]
    if not res:
        return None
    header = ["suite", "policy", "episodes", "success", "steps (median)"] + [f"{a} share" for a in ACTION_NAMES] + [
        "idle share", "idle throughout", "r_pos (mean)", "r_con (mean)", "steps clipped to 0 by r_thres",
        "steps with a detection"]
    t = Table("behaviour", "Policy behaviour: what each policy did and what the reward terms gave (per step, mean over episodes)", header)
    suites = list(dict.fromkeys(r["suite"] for r in sorted(res, key=lambda r: r["id"])))
    for suite in suites:
        sel_suite = [r for r in res if r["suite"] == suite]
        for p in [p for p in _policies(sel_suite, suite) if "seeds)" not in p]:
            eps = _by(sel_suite, policy=p)
            counts = np.zeros(len(ACTION_NAMES))
            for r in eps:
                counts += np.bincount([int(c) for c in r["action_trace"]], minlength=len(ACTION_NAMES))[: len(ACTION_NAMES)]
            shares = counts / max(counts.sum(), 1)
            idle = [_idle_steps(r) for r in eps]
            idle_share = sum(idle) / max(sum(len(r["action_trace"]) for r in eps), 1)
            idle_throughout = sum(bool(r["action_trace"]) and k == len(r["action_trace"]) for r, k in zip(eps, idle))
            mean = lambda key: f"{np.mean([r[key] for r in eps]):.3f}"  # noqa: E731
            t.rows.append([suite, p, str(len(eps)), f"{np.mean([r['success'] for r in eps]):.0%}",
                           f"{np.median([r['steps'] for r in eps]):.0f}"] + [f"{x:.0%}" for x in shares] + [
                f"{idle_share:.0%}", f"{idle_throughout}/{len(eps)}", mean("r_pos_mean"), mean("r_con_mean"),
                f"{np.mean([r['clipped_frac'] for r in eps]):.0%}", f"{np.mean([r['detected_frac'] for r in eps]):.0%}"])
    t.notes.append("`idle`: a step at which the camera did not move: `stay`, or a zoom command at its zoom limit "
                   "(`zoom_out` at the widest zoom is `stay` by another name). `idle throughout`: episodes idle at "
                   "every step (the policy acts like `static`).")
    return t


def _idle_steps(result: dict) -> int:
    """Steps of one episode at which the camera did not move: ``stay``, or a zoom command that left the zoom as it was."""
    from harness.env import ACTION_NAMES

    stay = str(ACTION_NAMES.index("stay"))
    zooms = {str(ACTION_NAMES.index("zoom_in")), str(ACTION_NAMES.index("zoom_out"))}
    z = result.get("zoom_trace") or []  # z[t] is the zoom before action t
    return sum(a == stay or (a in zooms and t + 1 < len(z) and z[t + 1] == z[t]) for t, a in enumerate(result["action_trace"]))


#: a suite's ``table:`` key -> the function that builds that table for one suite's results
_BUILDERS = {
    "table1": table1,
    "table2-distance": lambda res, suite, primary=None: _reward_table(
        res, suite, "table2_distance", "Table 2 (distance scene): R_total by route", "table2_distance", primary),
    "table2-speed": lambda res, suite, primary=None: _reward_table(
        res, suite, "table2_speed", "Table 2 (speed scene): R_total by speed level", "table2_speed", primary),
    "table3": table3,
    "table4": table4,
    "cross-domain": cross_domain,
    "premise": premise,
    "smoke": smoke,
    "attempts": attempts,
}
#: the table of each shipped suite, for results written without the run's plan
_DEFAULT_TABLES = {"confidence": "table1", "distance": "table2-distance", "speed": "table2-speed",
                   "false-target": "table3", "ablation": "table4", "cross-domain": "cross-domain",
                  "premise": "premise", "smoke": "smoke", "attempts": "attempts"}


def build_tables(results: list[dict], tables: dict[str, str] | None = None,
                 primary: dict[str, str | None] | None = None) -> list[Table]:
    """One table per suite in ``results``, chosen by the suite's ``table:`` key.

    :param tables: suite name -> table key (a run's ``plan.json`` has it); suites not named
        fall back to the shipped suites' tables.
    :param primary: suite name -> the policy its goal is checked on (see :func:`_primary`).
    """
    mapping = {**_DEFAULT_TABLES, **(tables or {})}
    suites = []
    for r in results:
        if r["suite"] not in suites:
            suites.append(r["suite"])
    order = list(_BUILDERS)
    # in table order; of two suites behind one table, a shipped suite keeps the plain file name
    suites.sort(key=lambda name: (order.index(mapping[name]) if mapping.get(name) in _BUILDERS else len(order),
                                  name not in _DEFAULT_TABLES))
    built, keys = [], set()
    for name in suites:
        builder = _BUILDERS.get(mapping.get(name, ""))
        t = builder(results, name, (primary or {}).get(name)) if builder else None
        if t is None:
            continue
        if t.key in keys:  # two suites behind one kind of table: keep both files
            t.key = f"{t.key}_{name}"
        keys.add(t.key)
        built.append(t)
    extra = behaviour(results)
    if extra is not None:
        built.append(extra)
    return built


def write_tables(results: list[dict], out: Path | str, tables_by_suite: dict[str, str] | None = None,
                 primary: dict[str, str | None] | None = None) -> list[Path]:
    """Write each table as Markdown, CSV and LaTeX, plus ``tables.md`` with all of them.

    :param tables_by_suite: suite name -> ``table:`` key; ``primary``: suite name -> the policy
        its goal is checked on (see :func:`build_tables`).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    tables = build_tables(results, tables_by_suite, primary)
    for t in tables:
        for ext, text in (("md", t.markdown()), ("csv", t.csv()), ("tex", t.latex())):
            p = out / f"{t.key}.{ext}"
            tmp = p.with_name(p.name + ".tmp")
            tmp.write_text(text)
            tmp.replace(p)
            written.append(p)
    (out / "tables.md").write_text("\n\n".join(t.markdown() for t in tables))
    written.append(out / "tables.md")
    if any(t.key == "premise" for t in tables):
        import json

        (out / "premise_summary.json").write_text(json.dumps(premise_summary(results), indent=1))
        written.append(out / "premise_summary.json")
    return written
