"""DQN training of a PTZ policy with Stable-Baselines3 (paper section 4.1).

One readable path, CleanRL-style: a typed config whose defaults are the
paper's hyperparameters, seeding in one place, then SB3 does the loop.
Configs come from a YAML file plus ``key=value`` overrides; the run folder
gets TensorBoard logs, periodic checkpoints with the replay buffer, an
evaluation callback, and the final ``policy.zip`` beside ``config.yaml``.
"""

from __future__ import annotations

import json
import re
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Optional

import gymnasium as gym
import numpy as np
import yaml

__all__ = ["DQNConfig", "GiveUpAfter", "load_config", "check_fields", "train", "latest_checkpoint", "ship_policy",
           "shipped_config_changes", "SuccessInfo",
           "learning_curve", "greedy_evaluations", "plot_learning_curve", "machine"]


@dataclass
class DQNConfig:
    """Paper defaults (section 4.1); what the paper does not give follows SB3's defaults."""

    total_timesteps: int = 158_720
    """training steps (the paper's 158,720)"""
    learning_rate: float = 1e-3
    """Adam learning rate"""
    buffer_size: int = 20_000
    """replay buffer size"""
    batch_size: int = 256
    gamma: float = 0.995
    target_update_interval: int = 100
    """steps between target network updates"""
    exploration_eps: float = 0.1
    """epsilon of the epsilon-greedy policy (constant, as in the paper, unless ``exploration_initial_eps`` is set)"""
    exploration_initial_eps: Optional[float] = None
    """epsilon at step 0, falling linearly to ``exploration_eps`` over ``exploration_fraction`` of the steps
    (None: ``exploration_eps`` from the start; the paper gives no schedule)"""
    exploration_fraction: float = 0.1
    """share of ``total_timesteps`` over which epsilon falls from ``exploration_initial_eps``"""
    exploration_repeat: Optional[float] = None
    """ez-greedy: an exploratory action is held for n steps, n drawn from a zeta distribution with this
    exponent (Dabney et al. 2021 use 2), at most 32 (:class:`harness.exploration.TemporallyExtendedDQN`);
    None: one step, plain epsilon-greedy (the paper's)"""
    learning_starts: int = 1000
    train_freq: int = 4
    gradient_steps: int = 1
    net_arch: list[int] = field(default_factory=lambda: [64, 64])
    """MLP hidden layers (ReLU), Figure 1"""
    seed: int = 0
    """seeds the envs, the networks and the exploration: the only seed"""
    n_envs: int = 1
    """parallel envs in worker processes (each keeps its own SAPIEN scene)"""
    detector: str = "yolov8n-onnx"
    """detector in the loop (the paper trains once and swaps detectors at evaluation)"""
    detector_kwargs: dict[str, Any] = field(default_factory=dict)
    """extra detector arguments, e.g. {threads: 1} when several trainings share the CPU"""
    env_id: str = "PTZ-v0"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """further env arguments, e.g. {response: PATH} for PTZSurrogate-v0's measured response table"""
    reward: dict[str, Any] = field(default_factory=dict)
    """RewardConfig overrides, e.g. {use_pos: false} for an ablation"""
    scenarios: dict[str, Any] = field(default_factory=dict)
    """ScenarioDistribution overrides"""
    give_up_after: Optional[int] = None
    """cut a training episode short (truncated, ``end_reason`` "gave_up") after this many observations in a
    row with nothing detected, so that long futile waits do not fill the replay buffer (None: never; the
    greedy evaluation during training and the suites always play up to 256 actions)"""
    checkpoint_every: int = 10_000
    """steps between checkpoints (model + replay buffer)"""
    eval_every: int = 10_000
    """steps between evaluations (0: none)"""
    eval_episodes: int = 5
    out: str = "runs/train/dqn"
    """run folder"""

    def __post_init__(self):
        for name, lo in (("total_timesteps", 1), ("buffer_size", 1), ("batch_size", 1), ("n_envs", 1), ("train_freq", 1)):
            if getattr(self, name) < lo:
                raise ValueError(f"{name}: must be at least {lo}, got {getattr(self, name)}")
        if not 0 < self.learning_rate < 1:
            raise ValueError(f"learning_rate: must be in (0, 1), got {self.learning_rate}")
        if not 0 <= self.gamma <= 1:
            raise ValueError(f"gamma: must be in [0, 1], got {self.gamma}")
        if not 0 <= self.exploration_eps <= 1:
            raise ValueError(f"exploration_eps: must be in [0, 1], got {self.exploration_eps}")
        if self.exploration_initial_eps is not None and not 0 <= self.exploration_initial_eps <= 1:
            raise ValueError(f"exploration_initial_eps: must be in [0, 1] or null, got {self.exploration_initial_eps}")
        if self.give_up_after is not None and self.give_up_after < 1:
            raise ValueError(f"give_up_after: must be at least 1 or null, got {self.give_up_after}")
        if self.exploration_repeat is not None and not self.exploration_repeat > 1:
            raise ValueError(f"exploration_repeat: the zeta exponent must be above 1 or null, got {self.exploration_repeat}")
        if not 0 < self.exploration_fraction <= 1:
            raise ValueError(f"exploration_fraction: must be in (0, 1], got {self.exploration_fraction}")
        # the nested overrides are checked now, not as a TypeError deep inside the first env
        from .env import ScenarioDistribution
        from .reward import RewardConfig

        for key, cls in (("reward", RewardConfig), ("scenarios", ScenarioDistribution)):
            check_fields(cls, getattr(self, key), key)


def check_fields(cls, data: Any, where: str) -> None:
    """Build ``cls(**data)`` to validate it; a bad key or value fails as a ValueError naming ``where.key``."""
    from pydantic import ValidationError

    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a mapping of keys to values, got {data!r}")
    try:
        cls(**data)
    except ValidationError as e:
        problems = []
        for err in e.errors():
            key = ".".join(str(p) for p in err["loc"])
            if err["type"] == "unexpected_keyword_argument":
                import difflib
                from dataclasses import fields as dc_fields

                close = difflib.get_close_matches(key, [f.name for f in dc_fields(cls)], n=1)
                problems.append(f"{where}.{key}: unknown key" + (f" (did you mean '{where}.{close[0]}'?)" if close else ""))
            else:
                problems.append(f"{where}.{key}: {err['msg']} (got {err.get('input')!r})")
        raise ValueError("; ".join(problems)) from None


def _coerce(value: str) -> Any:
    return yaml.safe_load(value)


def _merge(base: dict, over: dict) -> dict:
    """``over`` on top of ``base``; nested mappings (``reward``, ``scenarios``) merge key by key."""
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _read_config(p: Path, seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """A YAML config; ``base: FILE`` (relative to it) names a config it overrides."""
    if not p.is_file():
        raise FileNotFoundError(f"config file not found: {p}")
    if p.resolve() in seen:
        raise ValueError(f"{p}: 'base' configs form a loop")
    loaded = yaml.safe_load(p.read_text()) or {}
    if not isinstance(loaded, dict):
        raise ValueError(f"{p}: a config file must hold a mapping of keys to values")
    base = loaded.pop("base", None)
    if base is None:
        return loaded
    return _merge(_read_config(p.parent / str(base), (*seen, p.resolve())), loaded)


def load_config(path: Path | str | None = None, overrides: list[str] | None = None) -> DQNConfig:
    """A config from a YAML file plus ``key=value`` overrides (values parsed as YAML).

    A file may start from another (``base: dqn.yaml``) and override some of its keys.
    Unknown keys fail with the key named.
    """
    data: dict[str, Any] = _read_config(Path(path)) if path is not None else {}
    for item in overrides or []:
        if "=" not in item:
            raise ValueError(f"override {item!r} must look like key=value")
        key, value = item.split("=", 1)
        node = data
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = _coerce(value)
    known = {f.name for f in fields(DQNConfig)}
    unknown = sorted(set(data) - known)
    if unknown:
        import difflib

        hints = [f"{k!r}" + (f" (did you mean {m[0]!r}?)" if (m := difflib.get_close_matches(k, known, n=1)) else "") for k in unknown]
        raise ValueError(f"unknown config key(s): {', '.join(hints)}")
    types = {f.name: f.type for f in fields(DQNConfig)}
    for k, v in data.items():
        want = types[k]
        if want in ("int", int) and not (isinstance(v, int) and not isinstance(v, bool)):
            raise ValueError(f"{k}: expected an integer, got {v!r}")
        if want in ("float", float) and not isinstance(v, (int, float)):
            raise ValueError(f"{k}: expected a number, got {v!r}")
    return DQNConfig(**data)


def _checkpoint_steps(ckpt: Path) -> int:
    return int(ckpt.stem.split("_")[1])  # dqn_<steps>_steps.zip


def latest_checkpoint(run_dir: Path) -> Path | None:
    ckpts = sorted((run_dir / "checkpoints").glob("dqn_*_steps.zip"), key=_checkpoint_steps)
    return ckpts[-1] if ckpts else None


class SuccessInfo(gym.Wrapper):
    """At an episode's end, copies the env's ``info["success"]`` to ``info["is_success"]`` (SB3's
    ``rollout/success_rate``) and adds ``info["scenario_seed"]``, the seed of the scene it ran on
    (a Monitor CSV column: :mod:`harness.training_scenes` checks its replayed draws against it)."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            info["is_success"] = bool(info.get("success", False))
            scenario = getattr(self.env.unwrapped, "scenario", None)
            info["scenario_seed"] = scenario.seed if scenario is not None else -1
        return obs, reward, terminated, truncated, info


class GiveUpAfter(gym.Wrapper):
    """Truncates an episode once ``info["steps_undetected"]`` reaches ``steps`` (``end_reason`` "gave_up").

    A truncation, not a termination: SB3's replay buffer still bootstraps the last step's value
    (``TimeLimit.truncated``), so giving up costs the policy nothing it would not have lost anyway;
    it only stops a scene where nothing can be seen from filling the buffer with waits.

    :param steps: observations in a row with nothing detected after which the episode is cut.
    """

    def __init__(self, env: gym.Env, steps: int):
        super().__init__(env)
        self.steps = steps

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if not (terminated or truncated) and info["steps_undetected"] >= self.steps:
            truncated = True
            info["end_reason"] = "gave_up"
        return obs, reward, terminated, truncated, info


def segment_seed(seed: int, start_step: int) -> int:
    """The base seed of the envs of a training segment starting at ``start_step`` (env ``i`` gets ``base + i``).

    The first segment's is the config's seed. A resumed segment gets one of its own: resuming
    with the first segment's seeds would draw the first segment's scenes over again, in order.
    Bases of resumed segments start at 100,000, clear of the evaluation envs' (``seed + 10,000 + i``).
    """
    return seed if start_step == 0 else seed + 100_000 + start_step


def _make_env_fn(cfg: DQNConfig, rank: int, own_world: bool = False, monitor_dir: Path | None = None, start_step: int = 0,
                 training: bool = False):
    def make():
        from stable_baselines3.common.monitor import Monitor

        import harness  # noqa: F401 - registers the envs in the worker

        extra = {}
        if own_world:  # a SAPIEN scene of its own (built on first reset), not the process's shared one
            from scenes.world import World

            extra["world"] = World()
        env = gym.make(cfg.env_id, detector=cfg.detector, reward=cfg.reward, scenarios=cfg.scenarios,
                       detector_kwargs=cfg.detector_kwargs, **cfg.env_kwargs, **extra)
        if training and cfg.give_up_after is not None:
            env = GiveUpAfter(env, cfg.give_up_after)
        env = SuccessInfo(env)
        # one CSV per worker and run segment (episode return, length, wall time, end reason), the learning
        # curve's source: a resumed run starts new files named by the step it resumes from, so none is overwritten
        filename = None
        if monitor_dir is not None:
            monitor_dir.mkdir(parents=True, exist_ok=True)
            filename = str(monitor_dir / f"env{rank}-from{start_step:07d}")
        env = Monitor(env, filename=filename, info_keywords=("end_reason", "scenario_seed"))
        env.reset(seed=segment_seed(cfg.seed, start_step) + rank)
        return env

    return make


def make_vec_env(cfg: DQNConfig, offset: int = 0, own_world: bool = False, monitor_dir: Path | None = None,
                 start_step: int = 0, training: bool = False):
    """``cfg.n_envs`` envs: in this process for one, in worker processes for more.

    :param own_world: give each env its own SAPIEN world instead of the process's shared one.
    :param monitor_dir: where each env writes its per-episode Monitor CSV (none: not written).
    :param start_step: the training step the envs start at (a resumed run's checkpoint), in the CSVs' names.
    :param training: the envs the policy learns from (``cfg.give_up_after`` applies to these only).
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    fns = [_make_env_fn(cfg, offset + i, own_world, monitor_dir, start_step, training) for i in range(cfg.n_envs)]
    if cfg.n_envs == 1:
        return DummyVecEnv(fns)
    return SubprocVecEnv(fns, start_method="forkserver")


def train(cfg: DQNConfig, resume: bool = False, progress: bool = True) -> Path:
    """Train (or resume) a DQN policy; returns the path of the final ``policy.zip``."""
    import torch
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback
    from stable_baselines3.common.utils import set_random_seed

    run = Path(cfg.out)
    run.mkdir(parents=True, exist_ok=True)
    set_random_seed(cfg.seed)  # the one place randomness is seeded
    torch.set_num_threads(1)
    ckpt = latest_checkpoint(run) if resume else None
    if resume and ckpt is None:
        raise FileNotFoundError(f"--resume: no checkpoint in {run / 'checkpoints'}")
    start = _checkpoint_steps(ckpt) if ckpt is not None else 0
    env_seed = segment_seed(cfg.seed, start)
    env = make_vec_env(cfg, monitor_dir=run / "monitor", start_step=start, training=True)
    algo, algo_kwargs = DQN, {}
    if cfg.exploration_repeat is not None:
        from .exploration import TemporallyExtendedDQN

        algo, algo_kwargs = TemporallyExtendedDQN, {"exploration_repeat": cfg.exploration_repeat}
    if ckpt is not None:
        try:
            model = algo.load(str(ckpt), env=env, device="cpu")
        except Exception as e:  # noqa: BLE001
            env.close()
            raise ValueError(f"could not load checkpoint {ckpt}: {e}") from e
        buffer = ckpt.with_name(ckpt.stem.replace("dqn_", "dqn_replay_buffer_") + ".pkl")
        if buffer.is_file():
            model.load_replay_buffer(str(buffer))
            if model.replay_buffer.n_envs != cfg.n_envs:
                # SB3's buffer is shaped by the env count; mixing them fails deep inside with a reshape error
                env.close()
                raise ValueError(f"--resume: {run} was trained with n_envs={model.replay_buffer.n_envs}; "
                                 f"resume it with n_envs={model.replay_buffer.n_envs}, not {cfg.n_envs}")
        remaining = max(cfg.total_timesteps - model.num_timesteps, 0)
        # DQN.load re-seeds everything (the envs' next reset included) with the first segment's seed
        model.set_random_seed(env_seed)
    else:
        model = algo(
            "MlpPolicy",
            env,
            learning_rate=cfg.learning_rate,
            buffer_size=cfg.buffer_size,
            learning_starts=cfg.learning_starts,
            batch_size=cfg.batch_size,
            gamma=cfg.gamma,
            train_freq=cfg.train_freq,
            gradient_steps=cfg.gradient_steps,
            target_update_interval=cfg.target_update_interval,
            # without an initial epsilon, epsilon is constant from the start (paper: 0.1)
            exploration_fraction=cfg.exploration_fraction if cfg.exploration_initial_eps is not None else 1e-9,
            exploration_initial_eps=cfg.exploration_eps if cfg.exploration_initial_eps is None else cfg.exploration_initial_eps,
            exploration_final_eps=cfg.exploration_eps,
            policy_kwargs={"net_arch": list(cfg.net_arch)},
            tensorboard_log=str(run / "tb"),
            seed=cfg.seed,
            device="cpu",
            verbose=0,
            **algo_kwargs,
        )
        remaining = cfg.total_timesteps
    (run / "config.yaml").write_text(yaml.safe_dump(asdict(cfg), sort_keys=False))
    from detectors.registry import detector_version

    record = TrainingRecord(run, ckpt, detector_version=detector_version(cfg.detector), env_seed=env_seed,
                            stand_in=_stand_in(cfg))
    every = max(cfg.checkpoint_every // cfg.n_envs, 1)
    callbacks = [
        CheckpointCallback(save_freq=every, save_path=str(run / "checkpoints"), name_prefix="dqn", save_replay_buffer=True),
        _record_callback(record, every),
    ]
    eval_env = None
    if cfg.eval_every > 0:
        # evaluation runs in a world of its own, so it cannot re-lay out a training episode
        # (envs that do share a world also restore their episode before they step: World.restore)
        eval_cfg = DQNConfig(**{**asdict(cfg), "n_envs": 1})
        eval_env = make_vec_env(eval_cfg, offset=10_000, own_world=True)
        callbacks.append(
            # one log per segment (SB3 rewrites its evaluations.npz from scratch on every start)
            EvalCallback(eval_env, n_eval_episodes=cfg.eval_episodes, eval_freq=max(cfg.eval_every // cfg.n_envs, 1),
                         log_path=str(run / "eval" / f"from{record.start:07d}"), best_model_save_path=str(run / "best"),
                         deterministic=True)
        )
    try:
        model.learn(total_timesteps=remaining, callback=CallbackList(callbacks), progress_bar=progress,
                    reset_num_timesteps=ckpt is None, tb_log_name="dqn")
    finally:  # every env is closed on every path (worker processes included)
        if eval_env is not None:
            eval_env.close()
        env.close()
    final = run / "policy.zip"
    model.save(str(final))
    # a checkpoint at the very end too, so a finished run can be extended from exactly where it stopped
    model.save(str(run / "checkpoints" / f"dqn_{model.num_timesteps}_steps.zip"))
    model.save_replay_buffer(str(run / "checkpoints" / f"dqn_replay_buffer_{model.num_timesteps}_steps.pkl"))
    record.write(model.num_timesteps, finished=True)
    try:
        plot_learning_curve(run)
    except ValueError:  # no episode has ended yet (a very short run): nothing to plot
        pass
    return final


def _stand_in(cfg: "DQNConfig") -> dict | None:
    """On ``PTZSurrogate-v0`` (or ``PTZSearchSurrogate-v0``): which response table the stand-in detector
    draws from (its file, the command that measured it and a hash of its contents), so a policy names
    the table it learned on."""
    from .registration import SURROGATE_ENV_IDS

    if cfg.env_id not in SURROGATE_ENV_IDS:
        return None
    import hashlib

    from detectors.response import DRAWS, FRAME_JITTER, ResponseTable, response_table_path

    path = Path(cfg.env_kwargs.get("response") or response_table_path(cfg.detector))
    if not path.is_file():
        return None  # the env names the missing table, with the command that measures it
    root = Path(__file__).resolve().parent.parent
    shown = path.resolve().relative_to(root) if path.resolve().is_relative_to(root) else path
    return {"response_table": str(shown), "sha256": hashlib.sha256(path.read_bytes()).hexdigest()[:12],
            "command": ResponseTable.load(path).command, "draws": cfg.env_kwargs.get("draws", DRAWS[0]),
            "frame_jitter": cfg.env_kwargs.get("frame_jitter", FRAME_JITTER)}


class TrainingRecord:
    """``training.json``: the run's steps and wall time, one segment per start or resume.

    Rewritten at every checkpoint, so a segment that is killed still counts up to its last
    checkpoint (the steps after it are redone by the resumed segment, which starts there).
    A gap of more than ``PAUSE_S`` between two env steps is a pause (the process stopped with
    SIGSTOP to lend its cores, or the machine suspended), not training: each segment's
    ``seconds`` is its wall time and ``paused_seconds`` the part of it spent in such gaps, and
    ``steps_per_second`` and ``training_seconds_total`` leave the pauses out.
    """

    PAUSE_S = 300.0
    """no env step (greedy evaluation and checkpoint writes included) takes this long"""

    def __init__(self, run: Path, ckpt: Path | None, detector_version: str = "", env_seed: int | None = None,
                 stand_in: dict | None = None):
        """:param detector_version: fingerprint of the in-loop detector's weights this segment trains against.
        :param env_seed: the segment's env base seed (:func:`segment_seed`): env ``i`` is reset with ``env_seed + i``.
        :param stand_in: on ``PTZSurrogate-v0``, the response table the stand-in detector draws from (:func:`_stand_in`).
        """
        self.path = run / "training.json"
        self.detector_version = detector_version
        self.env_seed = env_seed
        self.stand_in = stand_in
        before = json.loads(self.path.read_text()).get("segments", []) if ckpt is not None and self.path.is_file() else []
        # records written before segments had step ranges: one segment from step 0
        before = [{**seg, "from_step": seg.get("from_step", 0), "to_step": seg.get("to_step", seg.get("steps", 0))} for seg in before]
        self.start = _checkpoint_steps(ckpt) if ckpt is not None else 0
        # a killed segment is kept up to the checkpoint this one resumes from
        self.before = [{**seg, "to_step": min(seg["to_step"], self.start)} for seg in before if seg["from_step"] < self.start]
        self.resumed_from = str(ckpt) if ckpt is not None else None
        self.t0 = time.time()
        self.paused = 0.0
        self._last_step = time.monotonic()

    def tick(self) -> None:
        """Called at every env step: a long gap since the last one counts as paused."""
        now = time.monotonic()
        if now - self._last_step > self.PAUSE_S:
            self.paused += now - self._last_step
        self._last_step = now

    def write(self, num_timesteps: int, finished: bool = False) -> None:
        elapsed = time.time() - self.t0
        seg = {"from_step": self.start, "to_step": int(num_timesteps), "seconds": round(elapsed, 1),
               "paused_seconds": round(self.paused, 1), "resumed_from": self.resumed_from, "finished": finished,
               "machine": machine(), "detector_version": self.detector_version, "env_seed": self.env_seed}
        if self.stand_in:
            seg["stand_in"] = self.stand_in
        segments = [*self.before, seg]
        done = int(num_timesteps) - self.start
        wall = sum(s["seconds"] for s in segments)
        tmp = self.path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(
            {"num_timesteps": int(num_timesteps), "seconds_this_run": seg["seconds"],
             "steps_per_second": round(done / max(elapsed - self.paused, 1e-9), 2), "resumed_from": self.resumed_from,
             "wall_seconds_total": round(wall, 1),
             "training_seconds_total": round(wall - sum(s.get("paused_seconds", 0.0) for s in segments), 1),
             "segments": segments}, indent=2))
        tmp.replace(self.path)


def _record_callback(record: TrainingRecord, every: int):
    """An SB3 callback that rewrites ``record`` every ``every`` calls (with the checkpoints)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class RecordCallback(BaseCallback):
        def _on_step(self) -> bool:
            record.tick()
            if self.n_calls % every == 0:
                record.write(self.num_timesteps)
            return True

    return RecordCallback()


def machine() -> dict[str, Any]:
    """What a training ran on: enough to compare its wall time with another's."""
    import os
    import platform

    return {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(), "system": platform.system(),
            "python": platform.python_version()}


def learning_curve(run_dir: Path | str, window: int = 50) -> dict[str, np.ndarray]:
    """Episodes of a run in the order they ended, from its Monitor CSVs (all workers, all resumed segments).

    A resumed segment starts at its checkpoint's step: the episodes a killed segment ran past that step
    were redone, so they are left out.

    :param window: episodes in the rolling mean.
    :returns: arrays ``steps`` (training steps when the episode ended), ``r`` (return), ``l`` (length),
        ``success`` (0/1) and the rolling means ``r_mean`` and ``success_rate``.
    """
    import csv
    import re

    segments: dict[int, list] = {}
    for f in (Path(run_dir) / "monitor").glob("env*-from*.monitor.csv"):
        start = int(re.search(r"-from(\d+)\.", f.name).group(1))
        with f.open() as fh:
            t_start = json.loads(fh.readline().lstrip("#"))["t_start"]  # SB3's header line: the file's start time
            segments.setdefault(start, []).extend(
                (t_start + float(row["t"]), float(row["r"]), int(row["l"]), row.get("end_reason") == "success")
                for row in csv.DictReader(fh))
    if not segments:
        raise ValueError(f"{run_dir}: no monitor files (monitor/env*-from*.monitor.csv)")
    starts = sorted(segments)
    steps, r, length, success = [], [], [], []
    for start, end in zip(starts, [*starts[1:], None]):
        at = start
        for _, ret, n, ok in sorted(segments[start]):
            at += n
            if end is not None and at > end:
                break
            steps.append(at), r.append(ret), length.append(n), success.append(float(ok))
    if not r:
        raise ValueError(f"{run_dir}: no finished episodes in its monitor files")
    r, success = np.array(r), np.array(success)
    kernel = np.ones(window)
    counts = np.convolve(np.ones(len(r)), kernel)[: len(r)]  # fewer than `window` episodes at the start

    def rolling(x):
        return np.convolve(x, kernel)[: len(x)] / counts

    return {"steps": np.array(steps), "r": r, "l": np.array(length), "success": success,
            "r_mean": rolling(r), "success_rate": rolling(success)}


def greedy_evaluations(run_dir: Path | str) -> dict[str, np.ndarray] | None:
    """The greedy evaluations of a run trained with ``eval_every`` (SB3's ``EvalCallback``), all segments.

    An evaluation a killed segment made past the step the next segment resumed from is left out.

    :returns: arrays ``steps``, ``r_mean`` (mean return) and ``success_rate`` per evaluation, and
        ``episodes`` (per evaluation, the most of any segment), or None for a run without evaluations.
    """
    files = sorted((Path(run_dir) / "eval").glob("from*/evaluations.npz"))
    if not files:
        return None
    starts = [int(f.parent.name[4:]) for f in files]
    steps, r_mean, success, episodes = [], [], [], 0
    for f, end in zip(files, [*starts[1:], None]):
        with np.load(f) as ev:
            episodes = max(episodes, ev["results"].shape[1])
            for k, t in enumerate(ev["timesteps"]):
                if end is None or t <= end:
                    steps.append(int(t)), r_mean.append(float(np.mean(ev["results"][k])))
                    success.append(float(np.mean(ev["successes"][k])) if "successes" in ev else np.nan)
    return {"steps": np.array(steps), "r_mean": np.array(r_mean), "success_rate": np.array(success), "episodes": episodes}


def plot_learning_curve(run_dir: Path | str | list, out: Path | str | None = None, window: int = 50) -> Path:
    """PNG of episode return and success rate against training steps (rolling mean over ``window`` episodes).

    :param run_dir: one run folder, or several to draw on the same axes (variants of one policy:
        their success rates compare directly; their returns each follow their own training reward).
    :param out: the PNG (default ``RUN_DIR/learning_curve.png``; required for several runs).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [Path(r) for r in run_dir] if isinstance(run_dir, (list, tuple)) else [Path(run_dir)]
    if out is None and len(runs) > 1:
        raise ValueError("several runs: name the PNG to write (out)")
    curves = [learning_curve(run, window) for run in runs]
    out = Path(out) if out is not None else runs[0] / "learning_curve.png"
    fig, (ax_r, ax_s) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    if len(runs) == 1:
        df = curves[0]
        ax_r.plot(df["steps"], df["r"], ".", ms=2, alpha=0.25, color="tab:blue", label="episode")
        ax_r.plot(df["steps"], df["r_mean"], color="tab:blue", label=f"mean of {window}")
        ax_s.plot(df["steps"], df["success_rate"], color="tab:green")
        ax_r.set_title(f"{runs[0].name}: {len(df['r'])} episodes, {int(df['steps'][-1]):,} steps")
        colours = ["k"]
    else:
        colours = []
        for run, df in zip(runs, curves):
            line, = ax_r.plot(df["steps"], df["r_mean"], label=f"{run.name} ({int(df['steps'][-1]):,} steps)")
            ax_s.plot(df["steps"], df["success_rate"], color=line.get_color())
            colours.append(line.get_color())
        ax_r.set_title(f"{len(runs)} trainings, rolling mean of {window} episodes")
    # the greedy policy, where the run evaluated it: the epsilon-greedy curve above need not rank policies
    for run, colour in zip(runs, colours):
        ev = greedy_evaluations(run)
        if ev is not None:
            label = f"greedy, {ev['episodes']} episodes" + (f" ({run.name})" if len(runs) > 1 else "")
            ax_r.plot(ev["steps"], ev["r_mean"], "o--", ms=4, lw=0.8, color=colour, label=label)
            ax_s.plot(ev["steps"], ev["success_rate"], "o--", ms=4, lw=0.8, color=colour)
    ax_r.set_ylabel("episode return (R_total)" if len(runs) == 1 else "episode return (own training reward)")
    ax_r.legend(loc="upper left", fontsize=8)
    ax_s.set_ylim(-0.02, 1.02)
    ax_s.set_ylabel(f"success rate ({window} episodes)")
    ax_s.set_xlabel("training steps")
    for ax in (ax_r, ax_s):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def ship_policy(run_dir: Path, name: str, command: str, checkpoint: Optional[Path] = None,
                selection: Optional[dict] = None) -> Path:
    """Copy a finished run's policy, config and training record into ``harness/shipped_policies/NAME``.

    :param checkpoint: ship this checkpoint (``RUN_DIR/checkpoints/dqn_N_steps.zip``) as the policy
        instead of the run's last one (``policy.zip``); the card says which.
    :param selection: how the checkpoint was chosen, recorded in the card.
    """
    import shutil

    from .policies import POLICIES_DIR

    dest = POLICIES_DIR / name
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy2(checkpoint if checkpoint is not None else run_dir / "policy.zip", dest / "policy.zip")
    for f in ("config.yaml", "training.json", "learning_curve.png"):
        if (run_dir / f).is_file() or f != "learning_curve.png":
            shutil.copy2(run_dir / f, dest / f)
    # the learning curve's sources: per-episode Monitor CSVs, TensorBoard scalars, greedy evaluations (all small)
    for folder in ("monitor", "tb", "eval"):
        if (run_dir / folder).is_dir():
            shutil.rmtree(dest / folder, ignore_errors=True)
            shutil.copytree(run_dir / folder, dest / folder)
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    record = json.loads((run_dir / "training.json").read_text())
    card = {"name": name, "command": command, "seed": cfg["seed"], "total_timesteps": cfg["total_timesteps"],
            "num_timesteps": record["num_timesteps"], "env_id": cfg.get("env_id", "PTZ-v0"), "gamma": cfg.get("gamma"),
            "detector": cfg["detector"], "reward": cfg["reward"],
            "scenarios": cfg["scenarios"], "n_envs": cfg["n_envs"], "training": record,
            # the in-loop detector's weights each segment trained against (a retrained detector makes the policy stale)
            "detector_versions": sorted({s["detector_version"] for s in record.get("segments", []) if s.get("detector_version")})}
    stand_ins = [s["stand_in"] for s in record.get("segments", []) if s.get("stand_in")]
    if stand_ins:  # PTZSurrogate-v0: the response tables the stand-in detector drew from
        card["stand_in"] = [dict(t) for t in {tuple(sorted(t.items())) for t in stand_ins}]
    if checkpoint is not None:
        card["checkpoint"] = {"file": Path(checkpoint).name, **(selection or {})}
        # the policy's own steps (SB3 names checkpoints dqn_N_steps.zip); the run's are in "training"
        card["num_timesteps"] = int(re.fullmatch(r".*_(\d+)_steps\.zip", Path(checkpoint).name).group(1))
    from stable_baselines3 import DQN

    from .inspect_policy import plot_action_map

    action_map = plot_action_map(DQN.load(str(dest / "policy.zip"), device="cpu"), dest / "policy_map.png", title=name)
    card["policy_map"] = {k: v for k, v in action_map.items() if k != "png"}
    (dest / "card.json").write_text(json.dumps(card, indent=2))
    return dest


# where a run was written and how often it saved or evaluated itself: not what it learned
_BOOKKEEPING_KEYS = ("out", "checkpoint_every", "eval_every", "eval_episodes", "total_timesteps")


def shipped_config_changes(shipped_config: Path, cfg: DQNConfig) -> list[str]:
    """The training settings in which a shipped policy's ``config.yaml`` differs from ``cfg``.

    A config edited after its policy shipped (``gamma`` in ``dqn.yaml``, which other configs
    start from) leaves the shipped policy trained on the old settings: it needs training again.
    Bookkeeping keys (``out``, checkpoint and evaluation cadence, the step budget, which the
    caller compares with the steps trained) are left out, and so is a key the shipped config
    lacks (added to :class:`DQNConfig` after the policy shipped, so it trained at the default).

    :return: ``"key: shipped -> now"`` for each differing key, empty when the policy is current.
    """
    shipped = yaml.safe_load(Path(shipped_config).read_text()) or {}
    now = yaml.safe_load(yaml.safe_dump(asdict(cfg), sort_keys=False))  # the form config.yaml is written in
    return [f"{key}: {shipped[key]!r} -> {value!r}" for key, value in now.items()
            if key not in _BOOKKEEPING_KEYS and key in shipped and shipped[key] != value]
