"""Experiment suites: small YAML files naming registry entries.

A suite lists detectors, policies (the baselines are added unless told
otherwise) and cells. A cell is one group of scenarios behind one table
cell: fixed ``ScenarioSpec`` fields plus a seeded distribution for the rest,
and where the camera aims at the start (``target``, ``decoy`` or ``away``
so that the target starts out of view). Episode ``i`` of a cell is the same
scenario for every detector and policy, so comparisons are paired.

Group suites (``paper``) only list ``includes``.
"""

from __future__ import annotations

import difflib
import fnmatch
import math
from pathlib import Path
from typing import Literal, Optional

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from scenes.errors import UserError

__all__ = ["CellSpec", "SuiteSpec", "SUITES_DIR", "list_suites", "load_suite", "expand_suite", "cell_scenario", "SuiteError", "BASELINES"]

SUITES_DIR = Path(__file__).resolve().parent / "suites"
#: baselines every suite runs unless it names its own: ``oracle`` steers by the ground-truth
#: box (privileged information, the upper bound), ``servo`` is the practitioner's controller
BASELINES = ("oracle", "servo", "random", "static")
Scale = Literal["quick", "paper"]


class SuiteError(UserError, ValueError):
    """A suite file that cannot be used; the message names the file and key."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class CellSpec(_Strict):
    name: str
    scenario: dict = Field(default_factory=dict, description="ScenarioSpec fields fixed for the cell")
    distribution: dict = Field(default_factory=dict, description="ScenarioDistribution overrides for the drawn fields")
    aim: Literal["target", "decoy", "away"] = "target"
    episodes: Optional[dict[Scale, int]] = Field(None, description="episodes of this cell for every policy (default: the "
                                                 "suite's episodes and baseline_episodes); policy_episodes still apply")
    cycle: dict[str, list] = Field(default_factory=dict, description="distribution keys that take their values in turn, one "
                                   "per episode (shifted by the cell's index), so a few episodes cover every value; "
                                   "a single name stands for a one-name list (weathers: [fog, snow])")

    @field_validator("cycle")
    @classmethod
    def _known_cycle_keys(cls, v: dict) -> dict:
        from harness.env import ScenarioDistribution
        from harness.train import check_fields

        for key, values in v.items():
            if not values:
                raise ValueError(f"cycle.{key}: needs at least one value")
            for value in values:
                check_fields(ScenarioDistribution, {key: _cycled(value)}, "cycle")
        return v

    @field_validator("distribution")
    @classmethod
    def _known_distribution_keys(cls, v: dict) -> dict:
        from harness.env import ScenarioDistribution
        from harness.train import check_fields

        check_fields(ScenarioDistribution, v, "distribution")
        return v


class SuiteSpec(_Strict):
    name: str
    description: str = ""
    table: Literal["table1", "table2-distance", "table2-speed", "table3", "table4", "cross-domain", "premise", "smoke", "attempts", "group"]
    detectors: list[str] = Field(default_factory=lambda: ["yolov8n-onnx"])
    policies: list[str] = Field(default_factory=lambda: ["dqn"])
    primary_policy: Optional[str] = Field(None, description="the policy the table's goal is checked on (default: dqn; "
                                          "a run's --policy replaces it)")
    baselines: list[str] = Field(default_factory=lambda: list(BASELINES))
    cells: list[CellSpec] = Field(default_factory=list)
    episodes: dict[Scale, int] = Field(default_factory=lambda: {"quick": 3, "paper": 10})
    baseline_episodes: Optional[dict[Scale, int]] = Field(None, description="episodes per cell for baselines (default: as episodes)")
    policy_episodes: dict[str, dict[Scale, int]] = Field(
        default_factory=dict, description="episodes per cell for the policies a name or pattern matches, e.g. "
        "{'dqn-seed*': {quick: 0, paper: 30}}: further seeds only at paper scale")
    seed: int = Field(0, ge=0)
    max_steps: int = Field(256, ge=1, le=10_000)
    includes: list[str] = Field(default_factory=list)

    @field_validator("detectors")
    @classmethod
    def _known_detectors(cls, v: list[str]) -> list[str]:
        from detectors.registry import list_detectors

        known = list_detectors()
        for name in v:
            if name not in known:
                close = difflib.get_close_matches(name, known, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ValueError(f"unknown detector {name!r}{hint}; known: {', '.join(known)}")
        return v

    @field_validator("policies", "baselines")
    @classmethod
    def _known_policies(cls, v: list[str]) -> list[str]:
        from harness.policies import POLICY_NAMES, PolicyError, split_policy_options

        # a pattern ("dqn-seed*") stands for the shipped policies it matches, none or several: the
        # suites name seeds and optional policies once and run whichever are shipped
        # options after "@" apply to every match: "dqn-seed*@eps=0.05"
        expanded = []
        for name in v:
            if "*" in name and not name.startswith("dqn:"):
                pattern, at, options = name.partition("@")
                expanded += [p + at + options for p in POLICY_NAMES
                             if fnmatch.fnmatchcase(p, pattern) and p not in BASELINES]
            else:
                expanded.append(name)
        v = list(dict.fromkeys(expanded))
        for full in v:
            try:
                name, _ = split_policy_options(full)
            except PolicyError as e:
                raise ValueError(str(e)) from None
            if name not in POLICY_NAMES and not name.startswith("dqn:"):
                close = difflib.get_close_matches(name, POLICY_NAMES, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ValueError(f"unknown policy {name!r}{hint}; known: {', '.join(POLICY_NAMES)}")
        return v

    @model_validator(mode="after")
    def _check(self) -> "SuiteSpec":
        if self.table == "group":
            if not self.includes:
                raise ValueError("includes: a group suite must include other suites")
        elif not self.cells:
            raise ValueError("cells: a suite needs at least one cell")
        for pattern, counts in self.policy_episodes.items():
            if set(counts) != {"quick", "paper"}:
                raise ValueError(f"policy_episodes.{pattern}: give episodes for both quick and paper, got {counts}")
        for cell in self.cells:
            if cell.episodes is not None and set(cell.episodes) != {"quick", "paper"}:
                raise ValueError(f"cells.{cell.name}.episodes: give episodes for both quick and paper, got {cell.episodes}")
        from scenes.spec import ScenarioSpec

        for cell in self.cells:  # fixed fields must be valid scenario fields
            try:
                ScenarioSpec(**cell.scenario)
            except ValidationError as e:
                err = e.errors()[0]
                loc = ".".join(str(p) for p in err["loc"])
                raise ValueError(f"cells.{cell.name}.scenario.{loc}: {err['msg']}") from None
        return self

    def n_episodes(self, scale: Scale, policy: str, cell: Optional[CellSpec] = None) -> int:
        """Episodes of ``policy`` in ``cell`` (or in a cell without its own count) at ``scale``.

        :param cell: a cell with its own ``episodes`` gives them to every policy that no
            ``policy_episodes`` pattern matches.
        """
        for pattern, counts in self.policy_episodes.items():
            if fnmatch.fnmatchcase(policy, pattern):
                return counts[scale]
        if cell is not None and cell.episodes is not None:
            return cell.episodes[scale]
        if policy in BASELINES and self.baseline_episodes is not None:
            return self.baseline_episodes[scale]
        return self.episodes[scale]


def list_suites() -> list[str]:
    return sorted(p.stem for p in SUITES_DIR.glob("*.yaml"))


def load_suite(name_or_path: str) -> SuiteSpec:
    """A suite by name (``eval/suites/NAME.yaml``) or by path; errors name the file and key."""
    p = Path(name_or_path)
    if not (p.suffix in (".yaml", ".yml") and p.is_file()):
        p = SUITES_DIR / f"{name_or_path}.yaml"
        if not p.is_file():
            known = list_suites()
            close = difflib.get_close_matches(name_or_path, known, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise SuiteError(f"unknown suite {name_or_path!r}{hint}; known: {', '.join(known)}")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as e:
        raise SuiteError(f"{p}: not valid YAML: {e}") from None
    if not isinstance(data, dict):
        raise SuiteError(f"{p}: a suite file must hold a mapping")
    try:
        return SuiteSpec(**data)
    except ValidationError as e:
        err = e.errors()[0]
        loc = ".".join(str(x) for x in err["loc"]) or "(root)"
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        raise SuiteError(f"{p}: {loc}: {msg}") from None


def expand_suite(suite: SuiteSpec) -> list[SuiteSpec]:
    """A group suite's members (recursively), or the suite itself."""
    if suite.table != "group":
        return [suite]
    out: list[SuiteSpec] = []
    for name in suite.includes:
        out += expand_suite(load_suite(name))
    return out


def _cycled(value):
    """A cycled value as a distribution field: a lone name or number is a one-element list."""
    return value if isinstance(value, list) else [value]


def cell_scenario(suite: SuiteSpec, cell_index: int, episode: int):
    """The scenario of episode ``episode`` of a cell: the same for every detector and policy."""
    from harness.env import ScenarioDistribution
    from scenes.camera import look_at_angles
    from scenes.spec import ROUTE_DISTANCES_M, CameraSpec, ScenarioSpec

    cell = suite.cells[cell_index]
    rng = np.random.default_rng([suite.seed, cell_index, episode])
    cam = CameraSpec(**cell.scenario.get("camera", {}))
    cycled = {key: _cycled(values[(episode + cell_index) % len(values)]) for key, values in cell.cycle.items()}
    spec = ScenarioDistribution(**{**cell.distribution, **cycled}).sample(rng, cam)
    spec = ScenarioSpec(**{**spec.model_dump(), **cell.scenario})
    if cell.aim == "decoy":
        if not spec.decoys:
            raise SuiteError(f"suite {suite.name}, cell {cell.name}: aim 'decoy' needs a decoy in the scenario")
        hfov = 2 * math.degrees(math.atan(math.tan(math.radians(cam.base_hfov_deg) / 2) / spec.initial_zoom))
        eye = [*cam.mount_xy_m, cam.mount_height_m]
        d = spec.decoys[0]
        pan, tilt = look_at_angles(eye, [ROUTE_DISTANCES_M[d.route] + 1.8, d.along_m, 0.9])
        pan += rng.uniform(-0.2, 0.2) * hfov / 2
        spec = spec.model_copy(update={"initial_pan_deg": pan, "initial_tilt_deg": tilt})
    elif cell.aim == "away":
        from scenes.routes import aim_away

        spec = aim_away(spec, rng)
    return spec
