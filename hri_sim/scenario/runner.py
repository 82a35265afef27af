"""The episode runner: one scenario, camera to thrusters, frame by frame.

Every frame period (``[scenario] frame_rate``, 10 Hz by default) the runner renders the robot's
camera (after the water model), detects tags in it (:class:`hri_sim.tags.TagDetector`), updates
the tracks (:class:`hri_sim.perception.TagTracker`), hands each accepted value of the card it
attends to to the language stage (:class:`hri_sim.language.Interpreter`) as a token, passes the
language's events and the robot's proprioception to the :class:`hri_sim.control.Controller`,
and steps the physics with the controller's effort for one frame period. The robot knows only
what the camera shows; the scenario's script and ground truth are used for the report alone.
The episode is deterministic given the seed (camera noise is the world's only randomness).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hri_sim.control import Controller, command_label
from hri_sim.control.loops import wrap_angle
from hri_sim.language import (
    PARAMETERS, Interpreter, SentenceAccepted, SentenceRejected, TokenIgnored, token_for_value,
)
from hri_sim.scenario.spec import Scenario

__all__ = ["Attention", "EpisodeLog", "FrameRecord", "TokenRecord", "run_episode"]


@dataclass(frozen=True)
class FrameRecord:
    """One frame of the episode, as logged.

    Attributes
    ----------
    t : float
        Time, s.
    detections : int
        Discs the detector found.
    tracks : tuple of (track_id, n_vouched, range_m)
        Every confirmed track.
    attended : int or None
        Id of the track the robot attends to.
    bits : str
        That track's fused bits ('' without one).
    range_est : float or None
        Its estimated range, m.
    range_true : float
        Ground truth distance from the camera to the card, m.
    depth, yaw : float
        Robot depth (m) and heading (rad).
    mode : str
        Controller mode.
    light : bool
        Acknowledgement light.
    """

    t: float
    detections: int
    tracks: tuple
    attended: int | None
    bits: str
    range_est: float | None
    range_true: float
    depth: float
    yaw: float
    mode: str
    light: bool


@dataclass(frozen=True)
class TokenRecord:
    """A value perception accepted, and what became of it.

    ``token`` is the token's name, or ``None`` if the value maps to no token; ``used`` says whether
    it went to the language stage (``False``: no token, or not the attended card). ``note`` says
    why a token was not used, or why the language ignored one that was (a ``go`` outside a
    sentence); it is empty otherwise.
    """

    t: float
    value: int
    token: str | None
    track_id: int
    range_m: float
    bearing_rad: float
    used: bool
    note: str = ""


@dataclass
class EpisodeLog:
    """Everything an episode produced (the report is made from this)."""

    scenario: Scenario
    seed: int
    frames: list[FrameRecord] = field(default_factory=list)
    tokens: list[TokenRecord] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)
    executed: tuple = ()
    pictures: list[str] = field(default_factory=list)
    parameters: dict = field(default_factory=dict)
    final_depth: float = math.nan
    final_range: float = math.nan
    closest_range: float = math.nan
    running: str | None = None      # command still running at the end
    pending: tuple = ()             # commands still waiting at the end
    last_reading: tuple | None = None  # (image, detections, t) of the last accepted token's frame
    wall_seconds: float = 0.0


class Attention:
    """Which card track the robot attends to (steers by, and takes tokens from).

    The current track while it is seen; when it is gone, for ``switch_time`` only a track where
    it was (bearing within ``bearing_gate`` rad, range within a factor ``exp(range_gate)``) and
    first seen after it was last seen, so a card hidden between two shows is picked up again and
    another tag in view, even close beside it, does not butt in;
    after that, the nearest confirmed track that has a vouched bit (or, failing one, a disc seen
    in ``min_hits`` frames: a card too far to read a bit of). ``None`` when there is none.

    Parameters
    ----------
    lost_time : float, keyword-only
        A track unseen for longer is not attended, s.
    switch_time, bearing_gate, range_gate : float, keyword-only
    min_hits : int, keyword-only
    """

    def __init__(self, *, lost_time: float, switch_time: float = 2.0, bearing_gate: float = 0.2,
                 range_gate: float = 0.3, min_hits: int = 5) -> None:
        self.lost_time = float(lost_time)
        self.switch_time = float(switch_time)
        self.bearing_gate = float(bearing_gate)
        self.range_gate = float(range_gate)
        self.min_hits = int(min_hits)
        self._last = None  # the last attended Track
        self._last_t = -math.inf
        self._last_azimuth = 0.0

    def update(self, tracks, t: float, *, yaw: float = 0.0):
        """The attended track among ``tracks`` (one frame's), or ``None``; ``yaw`` is the robot's
        heading (rad), so that where a card was is compared in the world's directions, not the
        camera's (the robot turns, shaking its head, between two shows)."""
        fresh = [tr for tr in tracks if tr.confirmed and t - tr.last_seen <= self.lost_time]
        chosen = next((tr for tr in fresh if self._last is not None and tr.track_id == self._last.track_id), None)
        if chosen is None:
            cands = [tr for tr in fresh if tr.n_vouched >= 1] or [tr for tr in fresh if tr.hits >= self.min_hits]
            if self._last is not None and t - self._last_t < self.switch_time:
                # A card shown again after a gap is a new track, first seen after the attended one
                # was last seen; a tag that was in view beside it all along is not that card.
                last = self._last
                cands = [tr for tr in cands
                         if abs(wrap_angle(yaw - tr.bearing - self._last_azimuth)) < self.bearing_gate
                         and abs(math.log(tr.range_m / last.range_m)) < self.range_gate
                         and tr.first_seen > last.last_seen]
            chosen = min(cands, key=lambda tr: (tr.range_m, tr.track_id)) if cands else None
        if chosen is not None:
            self.adopt(chosen, t, yaw=yaw)
        return chosen

    def start_on(self, tracks, track_id: int, token, t: float, *, pending: int, yaw: float = 0.0):
        """``token`` (a :class:`~hri_sim.language.Token` or None) read from the track ``track_id``
        of ``tracks``, with ``pending`` tokens in the open sentence (0: none open): where it is
        ``start`` and no sentence is open, a sentence begins on that tag, so it is attended from
        now on (a marker in view before the diver began keeps no hold). So too where the open
        sentence holds nothing but its ``start`` (``pending`` 1) and the tag that showed it is in
        view now: that tag shows no more than its ``start`` while another begins (a marker that
        shows ``start``, the diver's card beside it), and the newer ``start`` begins the sentence
        again, as a repeated one does on one tag. A card between two shows is out of view, and
        keeps its sentence. Returns the track so attended, or None (another token, a sentence
        open, or the track not among ``tracks``)."""
        if token is None or token.name != "start":
            return None
        if pending:
            holder = self._last
            seen = holder is not None and any(tr.track_id == holder.track_id and tr.detected for tr in tracks)
            if not (pending == 1 and seen and holder.track_id != track_id):
                return None
        track = next((tr for tr in tracks if tr.track_id == track_id), None)
        if track is not None:
            self.adopt(track, t, yaw=yaw)
        return track

    def adopt(self, track, t: float, *, yaw: float = 0.0) -> None:
        """Attend to ``track`` from now on (seen at time ``t``, the robot heading ``yaw``)."""
        self._last, self._last_t = track, t
        self._last_azimuth = yaw - track.bearing  # bearing is positive to the right, yaw to the left


def run_episode(scenario: Scenario, *, seed: int | None = None, out_dir: str | Path | None = None,
                video: bool = True, on_frame=None) -> EpisodeLog:
    """Run one episode of ``scenario``.

    Parameters
    ----------
    scenario : Scenario
    seed : int, optional, keyword-only
        Camera-noise seed; default ``scenario.seed``.
    out_dir : path, optional, keyword-only
        Where pictures (``pictures/``) and the video go; nothing is written without it.
    video : bool, keyword-only
        Write ``episode.mp4`` (robot view with detections and fused bits beside the chase view).
    on_frame : callable, optional, keyword-only
        Called with each :class:`FrameRecord` (progress display).

    Returns
    -------
    EpisodeLog
    """
    from hri_sim.perception import TagTracker
    from hri_sim.tags import TagDetector
    from hri_sim.world import UnderwaterWorld

    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario (see load_scenario), got {type(scenario).__name__}")
    seed = scenario.seed if seed is None else seed
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    wall0 = time.perf_counter()
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    log = EpisodeLog(scenario=scenario, seed=seed)
    world = UnderwaterWorld(scenario.world, seed=seed)
    writer = None
    try:
        dt = scenario.dt
        detector = TagDetector(jpeg_guard=False)  # the world's camera never compresses its frames
        tracker = TagTracker(intrinsics=world.camera_intrinsics("robot"),
                             card_diameter=scenario.world.card_diameter)
        interp = Interpreter(timeout=scenario.sentence_timeout)
        ctl = Controller(scenario.controller, dt=dt)
        lost_time = scenario.controller.lost_time
        if video and out is not None:
            from hri_sim.scenario.video import EpisodeVideo
            writer = EpisodeVideo(out / "episode.mp4", fps=scenario.frame_rate)
        attention = Attention(lost_time=lost_time)
        light = False
        closest = math.inf
        n = int(round(scenario.duration / dt))
        for k in range(n + 1):
            t = round(k * dt, 9)
            image = world.render("robot")
            dets = detector.detect(image)
            frame = tracker.update(t, dets)
            state = world.robot_state()
            yaw = float(state.rpy[2])
            target = attention.update(frame.tracks, t, yaw=yaw)
            attended_id = target.track_id if target is not None else None

            def handle(events):
                for ev in events:
                    if isinstance(ev, SentenceAccepted):
                        ctl.enqueue(ev.t, ev.commands)
                        log.events.append({"t": ev.t, "type": "accepted",
                                           "sentence": [tok.name for tok in ev.tokens],
                                           "commands": _labels(ev.commands)})
                    elif isinstance(ev, SentenceRejected):
                        ctl.reject(t)
                        log.events.append({"t": ev.t, "type": "rejected", "reason": ev.reason,
                                           "sentence": [tok.name for tok in ev.tokens]})
                    elif isinstance(ev, TokenIgnored):
                        log.events.append({"t": ev.t, "type": "ignored", "token": ev.token.name,
                                           "reason": ev.reason})

            for acc in frame.accepted:
                tok = token_for_value(acc.value)
                used = tok is not None and acc.track_id == attended_id
                if not used and (adopted := attention.start_on(
                        frame.tracks, acc.track_id, tok, t, pending=len(interp.pending), yaw=yaw)) is not None:
                    target, attended_id, used = adopted, acc.track_id, True
                events = interp.feed(tok, t) if used else []
                ignored = next((ev.reason for ev in events if isinstance(ev, TokenIgnored)), None)
                note = (("no token has this value" if tok is None else "not the card the robot attends to")
                        if not used else f"ignored by the language: {ignored}" if ignored else "")
                log.tokens.append(TokenRecord(t=t, value=acc.value, token=tok.name if tok else None,
                                              track_id=acc.track_id, range_m=acc.range_m,
                                              bearing_rad=acc.bearing_rad, used=used, note=note))
                if used:
                    ctl.acknowledge(t)
                    handle(events)
                    log.last_reading = (image, tuple(dets), t)
            handle(interp.poll(t))

            control = ctl.update(t, state, target, sentence_open=interp.in_sentence)
            if control.light != light:
                world.set_light(control.light)
                light = control.light
            if control.picture and out is not None:
                log.pictures.append(_save_picture(out, len(log.pictures) + 1, image))
            elif control.picture:
                log.pictures.append(f"picture_{len(log.pictures) + 1:03d}.png")
            cam_pos, _ = world.camera_pose("robot")
            true_range = float(np.linalg.norm(world.card_position() - cam_pos))
            closest = min(closest, true_range)
            rec = FrameRecord(
                t=t, detections=len(dets),
                tracks=tuple((tr.track_id, tr.n_vouched, tr.range_m) for tr in frame.tracks if tr.confirmed),
                attended=attended_id, bits=target.fused_bits if target is not None else "",
                range_est=target.range_m if target is not None else None, range_true=true_range,
                depth=float(state.depth), yaw=float(state.rpy[2]), mode=control.mode, light=light)
            log.frames.append(rec)
            if writer is not None:
                writer.add(image, dets, world.render("chase"), rec, ctl, log)
            if on_frame is not None:
                on_frame(rec)
            if k < n:
                world.step(control.command, dt)
        log.executed = ctl.executed
        log.parameters = dict(ctl.parameters)
        final = world.robot_state()
        log.final_depth = float(final.depth)
        log.final_range = log.frames[-1].range_true
        log.closest_range = closest
        log.running = ctl.running
        log.pending = tuple(command_label(c) for c in ctl.pending)
    finally:
        if writer is not None:
            writer.close()
        world.close()
    log.wall_seconds = time.perf_counter() - wall0
    return log


def _labels(commands) -> list[str]:
    from hri_sim.control import flatten_commands
    return [command_label(c) for c in flatten_commands(commands)]


def _save_picture(out: Path, index: int, image: np.ndarray) -> str:
    import imageio.v2 as imageio

    folder = out / "pictures"
    folder.mkdir(exist_ok=True)
    name = f"picture_{index:03d}.png"
    imageio.imwrite(folder / name, image)
    return name


def spoken_parameters(parameters: dict) -> dict:
    """Parameter values in the diver's units (heading in degrees)."""
    return {k: v / PARAMETERS[k].to_si for k, v in parameters.items() if k in PARAMETERS}
