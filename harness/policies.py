"""Controllers behind one interface: learned DQN policies and the baselines.

A policy maps the env's observation (and info) to an action. The baselines:

* ``static``: the camera as placed (always ``stay``), Table 1's "detector alone";
* ``random``: uniform random actions from a seeded generator;
* ``servo``: what a practitioner would use instead of RL: proportional
  centring of the best vehicle box, then zoom towards the expected area
  ``a_e``; zoom out when nothing is detected;
* ``oracle``: the same controller steering by the ground-truth target box
  (privileged information): the upper bound a learned policy is read against.
  Where the camera starts on a decoy (Table 3) it inspects the decoy instead
  (``follow="decoy"``): perfect inspection, the upper bound of judging it.

``dqn`` loads an SB3 DQN checkpoint (the shipped default, or ``dqn:PATH``). A learned
policy's name takes options after ``@``, comma-separated:

* ``dqn@eps=0.05`` acts epsilon-greedily (a random action with probability 0.05, seeded
  per episode), as DQN papers evaluate;
* ``dqn@sweep=18`` hands the camera to a built-in search (:class:`PanSweep`) once nothing
  has been detected for ``sweep_after`` observations in a row (default 4): widest zoom,
  the starting tilt, and a pan sweep 18 degrees either side of the starting pan, until
  something is detected and the policy acts again. A search written in, not learned:
  results carry the option in the policy's name.

``servo`` takes the same ``sweep`` and ``sweep_after`` (``servo@sweep=18``): the practitioner's
controller with the same search, so that what the sweep adds to a learned policy can be told
apart from what it adds to any controller. The other baselines take no options.
"""

from __future__ import annotations

import difflib
import json
from pathlib import Path
from typing import Any, Optional, Protocol

import numpy as np

from scenes.camera import PTZCommand, look_at_angles
from scenes.errors import UserError
from scenes.spec import CameraSpec

__all__ = ["Policy", "StaticPolicy", "RandomPolicy", "ServoPolicy", "OraclePolicy", "PanSweep", "DQNPolicy", "make_policy", "policy_version",
           "split_policy_options", "stale_policy", "BASELINES", "POLICY_NAMES", "POLICIES_DIR", "PolicyError"]

POLICIES_DIR = Path(__file__).resolve().parent / "shipped_policies"


class PolicyError(UserError, ValueError):
    """Unknown policy name or unusable checkpoint."""


class Policy(Protocol):
    name: str

    def reset(self, seed: int | None = None) -> None: ...

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> int: ...


class StaticPolicy:
    name = "static"
    revision = 0
    """bump when a change alters what a baseline does: a resumed run re-runs its recorded episodes
    (:func:`policy_version`; revision 0 is the empty fingerprint that results recorded before revisions carry)"""

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs, info) -> int:
        return int(PTZCommand.STAY)


class RandomPolicy:
    name = "random"
    revision = 0  # see StaticPolicy.revision

    def __init__(self, seed: int = 0):
        self.rng = np.random.default_rng(seed)

    def reset(self, seed: int | None = None) -> None:
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    def act(self, obs, info) -> int:
        return int(self.rng.integers(len(PTZCommand)))


class ServoPolicy:
    """Proportional visual servoing: centre first, then zoom to the expected area.

    Its dead zones come from the camera's step sizes: a pan or tilt action moves
    the view by a fixed fraction of the frame (:meth:`CameraSpec.step_fractions`),
    so a controller can only centre to within half a step, and a dead zone
    narrower than that oscillates across the target forever. Likewise it zooms
    only while one zoom action brings the box area closer to ``a_e`` (in ratio),
    with the same margin.

    :param camera: the camera it steers (default: :class:`CameraSpec`'s defaults).
    :param a_e: expected box-area ratio (the reward's).
    :param G: the state's area gain.
    :param margin: dead zones as a fraction of one step (0.5 is the bare minimum).
    :param sweep: half-width in degrees of a built-in :class:`PanSweep` that acts while nothing is
        detected (0: none; nothing detected, it zooms out and waits).
    :param sweep_after: observations in a row with nothing detected before the sweep takes over.
    """

    name = "servo"
    revision = 0  # see StaticPolicy.revision

    def __init__(self, camera: CameraSpec | None = None, a_e: float = 0.03, G: float | None = None, margin: float = 0.6,
                 sweep: float = 0.0, sweep_after: int = 4):
        self.camera = camera or CameraSpec()
        self.a_e = a_e
        self.G = G if G is not None else 1.0 / a_e
        self.margin = margin
        step_x, step_y = self.camera.step_fractions()
        # s_x and s_y span 2 across the frame, so one step is twice the frame fraction
        self.dead_zone = (margin * 2 * step_x, margin * 2 * step_y)
        self.sweep = PanSweep(self.camera, half_width_deg=sweep, after=sweep_after) if sweep > 0 else None

    def for_camera(self, camera: CameraSpec) -> "ServoPolicy":
        """The same controller for another camera (its dead zones and the sweep's steps follow the camera's)."""
        sweep = self.sweep
        return ServoPolicy(camera, a_e=self.a_e, G=self.G, margin=self.margin,
                           sweep=sweep.half_width_deg if sweep else 0.0, sweep_after=sweep.after if sweep else 4)

    def reset(self, seed: int | None = None) -> None:
        if self.sweep is not None:
            self.sweep.reset()

    def act(self, obs, info) -> int:
        if self.sweep is not None and self.sweep.takes_over(info):
            return self.sweep.act(obs, info)
        s_x, s_y, s_a = (float(v) for v in obs[:3])
        if s_a <= 0:  # nothing detected: widen the view
            return int(PTZCommand.ZOOM_OUT)
        zoom = float(info.get("zoom", self.camera.zoom_min)) if info else self.camera.zoom_min
        return self._steer(s_x, s_y, s_a / self.G, zoom)

    def _steer(self, s_x: float, s_y: float, a: float, zoom: float) -> int:
        """Centre (outside the dead zones), then zoom towards ``a_e``, then hold.

        :param a: the box's area ratio.
        """
        centre = self._centre(s_x, s_y)
        if centre is not None:
            return centre
        cam = self.camera
        if zoom < cam.zoom_max and a * cam.zoom_area_factor(zoom) ** self.margin < self.a_e:
            return int(PTZCommand.ZOOM_IN)
        if zoom > cam.zoom_min:
            z_out = max(zoom - cam.zoom_speed * cam.t_base_s / zoom, cam.zoom_min)
            if a / cam.zoom_area_factor(z_out) ** self.margin > self.a_e:
                return int(PTZCommand.ZOOM_OUT)
        return int(PTZCommand.STAY)

    def _centre(self, s_x: float, s_y: float) -> int | None:
        """The pan or tilt action that centres a box at (s_x, s_y), or None inside the dead zones."""
        dx, dy = abs(s_x) / self.dead_zone[0], abs(s_y) / self.dead_zone[1]
        if max(dx, dy) <= 1.0:
            return None
        if dx >= dy:
            return int(PTZCommand.RIGHT if s_x > 0 else PTZCommand.LEFT)
        return int(PTZCommand.DOWN if s_y > 0 else PTZCommand.UP)


_MAX_AREA = 0.25  # the oracle zooms past a_e at most until the box covers a quarter of the frame


class OraclePolicy(ServoPolicy):
    """The upper bound: steers by the ground-truth target box (privileged information).

    Like ``servo`` (the same dead zones from the camera's steps), but it sees the
    target's true box whatever the detector says, and turns towards the target
    when it is out of view. It zooms to the expected area ``a_e``; if the
    detector is not sure there (confidence at most ``success_conf``) it keeps
    zooming while zooming raises the confidence, up to a box covering a
    quarter of the frame, and holds. It stops after ``patience`` zoom-ins in a
    row that did not raise the confidence above the best seen: one step's
    sensor noise is no reason to give up. A learned policy is read against it.

    With ``follow="decoy"`` it steers by the ground-truth box of the decoy in view
    (the largest, if several) in the same way, and widens the view when none is:
    the upper bound of inspecting a false target closely enough to judge it.

    :param success_conf: the success rule's confidence threshold.
    :param patience: zoom-ins past ``a_e`` in a row without a new best confidence before it holds.
    :param follow: ``target`` or ``decoy``: whose ground-truth box it steers by.
    """

    name = "oracle"
    revision = 0  # see StaticPolicy.revision; it steers with servo's _centre: a change there is a change here too

    def __init__(self, camera: CameraSpec | None = None, a_e: float = 0.03, G: float | None = None, margin: float = 0.6,
                 success_conf: float = 0.9, patience: int = 2, follow: str = "target"):
        super().__init__(camera, a_e, G, margin)
        if follow not in ("target", "decoy"):
            raise PolicyError(f"the oracle follows the target or a decoy, not {follow!r}")
        self.success_conf = success_conf
        self.patience = patience
        self.follow = follow
        self.reset()

    def for_camera(self, camera: CameraSpec) -> "OraclePolicy":
        return OraclePolicy(camera, a_e=self.a_e, G=self.G, margin=self.margin, success_conf=self.success_conf,
                            patience=self.patience, follow=self.follow)

    def reset(self, seed: int | None = None) -> None:
        self._best_conf = 0.0
        self._zoomed_past_a_e = False  # the last action zoomed in beyond a_e
        self._fruitless = 0  # zoom-ins past a_e in a row without a new best confidence

    @property
    def _zooming_helps(self) -> bool:
        return self._fruitless < self.patience

    def act(self, obs, info) -> int:
        cam = self.camera
        zoom = float(info.get("zoom", cam.zoom_min))
        conf = float(info.get("confidence", 0.0))
        if self._zoomed_past_a_e and self._zooming_helps:
            self._fruitless = 0 if conf > self._best_conf else self._fruitless + 1
        self._best_conf = max(self._best_conf, conf)
        self._zoomed_past_a_e = False
        if self.follow == "decoy":
            decoys = [o for o in info.get("gt_objects", []) if o["cls"] == "decoy"]
            box = max(decoys, key=lambda o: o["pixels"])["box"] if decoys else None
            if box is None:  # no decoy in view: widen the view to find it again
                return int(PTZCommand.ZOOM_OUT if zoom > cam.zoom_min else PTZCommand.STAY)
        else:
            box = info.get("gt_box")
            if box is None:  # out of view: turn towards where the target is
                return self._turn_towards(info)
        x0, y0, x1, y1 = (float(v) for v in box)
        w, h = cam.width, cam.height
        s_x, s_y = ((x0 + x1) / 2 - w / 2) / (w / 2), ((y0 + y1) / 2 - h / 2) / (h / 2)
        a = (x1 - x0) * (y1 - y0) / (w * h)
        centre = self._centre(s_x, s_y)
        if centre is not None:
            return centre
        grows = cam.zoom_area_factor(zoom) ** self.margin
        if zoom < cam.zoom_max and a * grows < self.a_e:
            return int(PTZCommand.ZOOM_IN)
        if zoom < cam.zoom_max and conf <= self.success_conf and self._zooming_helps and a * grows < _MAX_AREA:
            self._zoomed_past_a_e = True
            return int(PTZCommand.ZOOM_IN)
        if zoom > cam.zoom_min and a > _MAX_AREA:
            return int(PTZCommand.ZOOM_OUT)
        return int(PTZCommand.STAY)

    @staticmethod
    def _turn_towards(info) -> int:
        pan, tilt = look_at_angles(info["camera_xyz"], info["target_xyz"])
        d_pan = (pan - float(info["pan"]) + 180.0) % 360.0 - 180.0
        d_tilt = tilt - float(info["tilt"])
        if abs(d_pan) >= abs(d_tilt):
            return int(PTZCommand.LEFT if d_pan > 0 else PTZCommand.RIGHT)
        return int(PTZCommand.UP if d_tilt > 0 else PTZCommand.DOWN)


class PanSweep:
    """A search for a target nobody sees: widest zoom, the starting tilt, then pan back and forth.

    What a learned policy on ``PTZ-v0``'s 3-value state cannot do by itself (it sees the same
    ``(0, 0, 0)`` wherever the camera points, so it turns one way only): it reads how far the
    camera has turned since the episode began (``info["pan_from_start"]``, ``"tilt_from_start"``,
    the camera's own encoders, no privileged information) and sweeps between ``+-half_width_deg``
    about the starting pan, first to the right. It takes over once nothing has been detected for
    ``after`` observations in a row (``info["steps_undetected"]``), so a detection lost for a
    frame or two is left to the policy, and hands the camera back once something has been
    detected in ``confirm`` observations in a row: a box that flickers in and out at the frame's
    edge (a weak detection the policy would turn towards and lose again) does not stop the
    search, while a car the sweep pans onto stays in view one pan further.

    :param camera: the camera it steers (its zoom range and tilt step).
    :param half_width_deg: how far either side of the starting pan the sweep turns back.
    :param after: observations in a row with nothing detected before it takes over (1: at once).
    :param confirm: observations in a row with a detection before it hands the camera back.
    """

    revision = 1
    """bump when a change alters what the sweep does: results of a policy with a sweep carry it
    (:func:`policy_version`), so a resumed run runs their episodes again"""

    def __init__(self, camera: CameraSpec | None = None, half_width_deg: float = 18.0, after: int = 4, confirm: int = 2):
        if half_width_deg <= 0 or after < 1 or confirm < 1:
            raise PolicyError(f"a sweep needs a half-width above 0 degrees, after >= 1 and confirm >= 1, "
                              f"not {half_width_deg}, {after}, {confirm}")
        self.camera = camera or CameraSpec()
        self.half_width_deg = half_width_deg
        self.after = after
        self.confirm = confirm
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self._panning = PTZCommand.RIGHT
        self._searching = False
        self._seen = 0  # observations in a row with a detection while searching

    def takes_over(self, info: dict[str, Any]) -> bool:
        """Whether the sweep acts at this observation, not the policy. Call it once per observation."""
        waited = int(info.get("steps_undetected", 0))
        if waited >= self.after:
            self._searching, self._seen = True, 0
        elif self._searching:
            self._seen = self._seen + 1 if waited == 0 else 0
            self._searching = self._seen < self.confirm
        return self._searching

    def act(self, obs, info: dict[str, Any]) -> int:
        cam = self.camera
        zoom = float(info.get("zoom", cam.zoom_min))
        if zoom > cam.zoom_min:
            return int(PTZCommand.ZOOM_OUT)
        tilt_step = cam.tilt_speed_dps * cam.t_base_s / zoom  # one tilt action, in degrees, at this zoom
        tilted = float(info.get("tilt_from_start", 0.0))
        if abs(tilted) > tilt_step / 2:
            return int(PTZCommand.DOWN if tilted > 0 else PTZCommand.UP)
        turned = float(info.get("pan_from_start", 0.0))  # pan falls as the camera turns right
        if self._panning == PTZCommand.RIGHT and turned <= -self.half_width_deg:
            self._panning = PTZCommand.LEFT
        elif self._panning == PTZCommand.LEFT and turned >= self.half_width_deg:
            self._panning = PTZCommand.RIGHT
        return int(self._panning)


class DQNPolicy:
    """A trained SB3 DQN, acting greedily.

    A policy trained on an extended observation (``PTZExtended-v0``, ``PTZSearch-v0``,
    ``PTZTurned-v0``, ``PTZSeek-v0``: told apart by its length, :func:`harness.env.observation_builder`) is
    given the same features, built from ``PTZ-v0``'s observation, its info and the action it
    took last, so every suite runs it on the same ``PTZ-v0`` episodes as the rest.

    :param path: a ``policy.zip`` or a folder holding one.
    :param name: the name results carry.
    :param eps: probability of a uniformly random action instead of the greedy one (0: greedy).
    :param sweep: half-width in degrees of a built-in :class:`PanSweep` that acts while nothing is
        detected (0: none, the policy alone); it steers the default :class:`CameraSpec`, the suites' camera.
    :param sweep_after: observations in a row with nothing detected before the sweep takes over.
    """

    def __init__(self, path: Path | str, name: str = "dqn", eps: float = 0.0, sweep: float = 0.0, sweep_after: int = 4):
        from stable_baselines3 import DQN

        p = Path(path)
        if p.is_dir():
            p = p / "policy.zip"
        if not p.is_file():
            raise PolicyError(f"policy checkpoint not found: {p} (train one with `harness train`)")
        try:
            self.model = DQN.load(str(p), device="cpu")
        except Exception as e:  # noqa: BLE001 - any load failure means a bad file
            raise PolicyError(f"could not load policy {p}: {e}") from e
        self.name = name
        self.path = p
        from .env import observation_builder

        #: the observation it was trained on, rebuilt from PTZ-v0's: None, or the function that builds it
        self._features = observation_builder(self.model.observation_space.shape[0])
        self.extended = self._features is not None
        self._last_action: int | None = None
        self.eps = eps
        self.rng = np.random.default_rng(0)
        self.sweep = PanSweep(half_width_deg=sweep, after=sweep_after) if sweep > 0 else None

    def reset(self, seed: int | None = None) -> None:
        self._last_action = None
        if self.sweep is not None:
            self.sweep.reset()
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    def act(self, obs, info) -> int:
        if self.sweep is not None and self.sweep.takes_over(info):
            self._last_action = self.sweep.act(obs, info)
            return self._last_action
        obs = np.asarray(obs, np.float32)
        if self._features is not None and obs.shape != self.model.observation_space.shape:
            obs = self._features(obs, info, self._last_action)
        action, _ = self.model.predict(obs, deterministic=True)
        if self.eps > 0 and self.rng.random() < self.eps:
            action = self.rng.integers(self.model.action_space.n)
        self._last_action = int(action)
        return int(action)


def _shipped() -> dict[str, str]:
    """Policy name -> folder under harness/shipped_policies/ holding a ``policy.zip``.

    The folder ``dqn_no_rpos`` ships the policy ``dqn-no-rpos``; a further seed of a policy ships
    as ``NAME_seedK`` (``dqn-seed1``), the daylight-only one as ``dqn_day`` (``dqn-day``).
    """
    if not POLICIES_DIR.is_dir():
        return {}
    return {d.name.replace("_", "-"): d.name for d in sorted(POLICIES_DIR.iterdir()) if (d / "policy.zip").is_file()}


#: the baselines by name: the policies that need no weights
BASELINES = {p.name: p for p in (StaticPolicy, RandomPolicy, ServoPolicy, OraclePolicy)}
#: name -> shipped DQN policies (folders under harness/shipped_policies/)
_SHIPPED = _shipped()
POLICY_NAMES = (*BASELINES, *_SHIPPED)


#: options a learned policy's name may carry after "@", with their types
_OPTIONS = {"eps": float, "sweep": float, "sweep_after": int}
#: the options a baseline takes (a baseline not named takes none)
_BASELINE_OPTIONS = {"servo": ("sweep", "sweep_after")}


def split_policy_options(name: str) -> tuple[str, dict[str, Any]]:
    """``"dqn@eps=0.05,sweep=18"`` -> ``("dqn", {"eps": 0.05, "sweep": 18.0})``; a name without ``@`` has no options.

    :raises PolicyError: an unknown option, a malformed one, or an option the baseline does not take.
    """
    if "@" not in name:
        return name, {}
    base, _, spec = name.partition("@")
    known = _BASELINE_OPTIONS.get(base, ()) if base in BASELINES else tuple(_OPTIONS)
    if not known:
        raise PolicyError(f"policy {name!r}: options (@...) are for learned policies and servo, not the baseline {base!r}")
    opts: dict[str, Any] = {}
    for item in spec.split(","):
        key, eq, value = item.partition("=")
        if key not in known or not eq:
            whose = f" for the baseline {base}" if base in BASELINES else ""
            raise PolicyError(f"policy {name!r}: unknown option {item!r}{whose}; known: " + ", ".join(f"{k}=VALUE" for k in known))
        try:
            opts[key] = _OPTIONS[key](value)
        except ValueError:
            kind = "a whole number" if _OPTIONS[key] is int else "a number"
            raise PolicyError(f"policy {name!r}: {key} must be {kind}, got {value!r}") from None
    if not 0.0 <= opts.get("eps", 0.0) <= 1.0:
        raise PolicyError(f"policy {name!r}: eps must be between 0 and 1")
    if not opts.get("sweep", 1.0) > 0 or opts.get("sweep_after", 1) < 1:  # "not >" refuses nan too
        raise PolicyError(f"policy {name!r}: sweep is a half-width in degrees above 0, sweep_after a count of 1 or more")
    if "sweep_after" in opts and "sweep" not in opts:
        raise PolicyError(f"policy {name!r}: sweep_after sets when a sweep starts; give sweep=DEGREES too")
    return base, opts


def policy_version(name: str) -> str:
    """A learned policy's weights fingerprint (first 12 hex digits of the SHA-256 of its ``policy.zip``);
    for a baseline, its :attr:`StaticPolicy.revision` (``""`` for revision 0, else ``"rev<N>"``). A name
    with a built-in sweep (``@sweep=DEG``) adds ``"+sweep<N>"``, :attr:`PanSweep.revision`.

    Results carry it, so a resumed run re-runs the episodes of a policy retrained or a baseline changed since.
    """
    import hashlib

    name, opts = split_policy_options(name)
    # a built-in sweep is code, not weights: its revision joins the fingerprint
    sweep = f"+sweep{PanSweep.revision}" if "sweep" in opts else ""
    if name in BASELINES:
        revision = BASELINES[name].revision
        return (f"rev{revision}" if revision else "") + sweep
    if name in _SHIPPED:
        path = POLICIES_DIR / _SHIPPED[name] / "policy.zip"
    elif name.startswith("dqn:"):
        path = Path(name[4:])
        path = path / "policy.zip" if path.is_dir() else path
    else:
        return sweep
    return (hashlib.sha256(path.read_bytes()).hexdigest()[:12] if path.is_file() else "") + sweep


def stale_policy(name: str) -> Optional[str]:
    """Why a shipped policy's results would not be its own detector's, or None.

    A policy learns against the in-loop detector's scores: once that detector's weights change,
    the policy is stale until retrained. Its card names the weights it trained against
    (``detector_versions``); a card without them is taken as current.
    """
    from detectors.registry import detector_version

    name, _ = split_policy_options(name)
    card_path = POLICIES_DIR / _SHIPPED[name] / "card.json" if name in _SHIPPED else None
    if card_path is None or not card_path.is_file():
        return None
    card = json.loads(card_path.read_text())
    trained, det = card.get("detector_versions") or [], card.get("detector", "")
    now = detector_version(det) if det else ""
    if not trained or not now or now in trained:
        return None
    return (f"{name} was trained against {det} weights {', '.join(trained)}, and the shipped {det} is now {now}: "
            f"retrain it (scripts/train_policies.sh {_SHIPPED[name]})")


def make_policy(name: str, seed: int = 0) -> Policy:
    """Build a policy by name: a baseline, a shipped DQN, or ``dqn:PATH``; options after ``@``
    (:func:`split_policy_options`): ``eps``, ``sweep``, ``sweep_after`` for learned ones, the sweep's for ``servo``."""
    full = name
    name, opts = split_policy_options(name)
    if name == "static":
        return StaticPolicy()
    if name == "random":
        return RandomPolicy(seed)
    if name == "servo":
        return ServoPolicy(**opts)
    if name == "oracle":
        return OraclePolicy()
    if name in _SHIPPED:
        return DQNPolicy(POLICIES_DIR / _SHIPPED[name], name=full, **opts)
    if name.startswith("dqn:"):
        return DQNPolicy(name[4:], name=full, **opts)
    close = difflib.get_close_matches(name, POLICY_NAMES, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise PolicyError(f"unknown policy {name!r}{hint}; known: {', '.join(POLICY_NAMES)}, or dqn:PATH")
