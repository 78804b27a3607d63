"""Episode media: :func:`record_gif` writes one episode of a policy as an animated GIF.

Why ours stays beside gymnasium's ``RecordVideo``: that records the env's own ``render()`` per
step of the wrapped env; a grasp-level step is a whole attempt (one frame), so the attempt's
control steps are drawn here, with a camera and an overlay of each step's phase and force.

The GIF is meant to be read by a person judging a grasp: frames are 480x360 by default, the
camera is fixed on the whole task (:func:`task_view`: the object's area, the lift, the carry and
the place target, marked by a red disc) or, with ``follow``, follows the fingers and the object
(:func:`follow_view`), and every frame carries an overlay (:func:`annotate`) in its top-left corner
with the step number, the episode phase (``info["phase"]`` of the env) and the clamping force.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from kgad.sim.scene import TABLE_TOP

DEFAULT_SIZE: tuple[int, int] = (480, 360)
"""Default GIF frame size (width, height) in pixels."""

DEFAULT_VIEW: dict[str, float] = {"distance": 0.36, "yaw": 40.0, "pitch": -20.0}
"""Close-up camera around the followed target (keywords of :meth:`kgad.sim.client.Sim.render`)."""

#: The sim's name of the place target's disc while a GIF is recorded.
PLACE_MARKER = "place_marker"

FONT_SIZE = 16
"""Overlay text size in pixels (where Pillow's default font is scalable)."""

def overlay_text(step: int, info: Mapping[str, Any]) -> str:
    """The overlay's lines: step and phase, then the clamping force (and its peak, if known)."""
    lines = [f"step {int(step)}  {info.get('phase', '-')}"]
    force = info.get("grip_force")
    grip = f"grip {float(force):.1f} N" if force is not None else "grip - N"
    peak = info.get("peak_force")
    if peak is not None:
        grip += f"  peak {float(peak):.1f} N"
    lines.append(grip)
    return "\n".join(lines)


@lru_cache(maxsize=1)
def _font() -> Any:
    """Pillow's default font, at :data:`FONT_SIZE` where the Pillow version can scale it."""
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=FONT_SIZE)
    except (TypeError, OSError, ImportError, ValueError):  # old Pillow or no FreeType
        return ImageFont.load_default()


def annotate(frame: np.ndarray, step: int, info: Mapping[str, Any]) -> np.ndarray:
    """``frame`` (h, w, 3) uint8 with :func:`overlay_text` on a semi-opaque dark box, top left.

    Returns a new array of the same shape and dtype; ``frame`` is not modified.
    """
    from PIL import Image, ImageDraw

    text = overlay_text(step, info)
    font = _font()
    image = Image.fromarray(np.ascontiguousarray(frame, dtype=np.uint8)).convert("RGBA")
    pad, margin = 4, 4
    measure = ImageDraw.Draw(image)
    left, top, right, bottom = measure.multiline_textbbox((0, 0), text, font=font, spacing=2)
    box = (margin, margin, margin + right - left + 2 * pad, margin + bottom - top + 2 * pad)
    layer = Image.new("RGBA", image.size, (0, 0, 0, 0))
    draw = ImageDraw.Draw(layer)
    draw.rectangle(box, fill=(0, 0, 0, 160))
    draw.multiline_text(
        (margin + pad - left, margin + pad - top), text, font=font, fill=(255, 255, 255, 255), spacing=2
    )
    out = Image.alpha_composite(image, layer).convert("RGB")
    return np.asarray(out, dtype=np.uint8).copy()


def follow_view(env: Any, camera: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Camera keywords for :meth:`kgad.sim.client.Sim.render` that frame the fingers and the object.

    The target is the midpoint of the object's position and the gripper's TCP, now, seen from
    :data:`DEFAULT_VIEW`; ``camera`` overrides any keyword (a given ``target`` replaces the
    followed one).
    """
    view: dict[str, Any] = {**DEFAULT_VIEW, **(camera or {})}
    if "target" not in view:
        base = env.unwrapped
        obj = np.asarray(base.object.pose_quat()[0], dtype=float)
        tcp = np.asarray(base.robot.tcp_pose()[0], dtype=float)
        view["target"] = tuple(float(v) for v in 0.5 * (obj + tcp))
    return view


#: The fixed camera of :func:`task_view` (keywords of :meth:`kgad.sim.client.Sim.render`).
TASK_VIEW: dict[str, float] = {"distance": 0.34, "yaw": 0.0, "pitch": -10.0}


def task_view(env: Any, camera: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """A fixed view of the whole task: its target midway between the area's centre and the place
    target, half the lift above the object's top, seen from :data:`TASK_VIEW` (0 yaw: across
    the carry); ``camera`` overrides any keyword."""
    view: dict[str, Any] = {**TASK_VIEW, **(camera or {})}
    if "target" not in view:
        task = env.unwrapped.task
        x, y = 0.5 * (task.centre[0] + task.place_target[0]), 0.5 * (task.centre[1] + task.place_target[1])
        view["target"] = (float(x), float(y), float(task.top + 0.5 * task.lift_height))
    return view


def record_gif(
    env: Any,
    policy: Callable[[np.ndarray], np.ndarray],
    path: str | Path,
    seed: int = 0,
    every: int = 2,
    size: tuple[int, int] = DEFAULT_SIZE,
    max_steps: int | None = None,
    camera: dict[str, Any] | None = None,
    progress: bool = False,
    follow: bool = False,
) -> dict[str, Any]:
    """Run one episode of ``policy`` in ``env`` and write every ``every``-th frame to a GIF.

    Frames come from the environment's simulation with the CPU TinyRenderer at ``size``
    (width, height), whatever the env's ``render_mode``. The camera is fixed on the task
    (:func:`task_view`, the place target marked) or, with ``follow``, follows the midpoint of the
    object and the TCP each frame (:func:`follow_view`); ``camera`` overrides its keywords (of
    :meth:`kgad.sim.client.Sim.render`: target, distance, yaw, pitch). Each frame is labelled by
    :func:`annotate` with its step (0 for the reset), phase and clamping force. ``policy`` maps
    an observation to an action; if it has a ``reset()`` it is called first. Returns the last
    step's ``info`` (plus ``frames``, the number of frames written, and ``steps``). ``progress``:
    a tqdm bar on stderr over the episode's steps.
    """
    import imageio.v3 as iio

    base = env.unwrapped
    sim = base.sim
    width, height = int(size[0]), int(size[1])

    def frame(step: int, info: Mapping[str, Any]) -> np.ndarray:
        view = follow_view(env, camera) if follow else task_view(env, camera)
        image = sim.render(width=width, height=height, **view)
        return annotate(image, step, info)

    reset = getattr(policy, "reset", None)
    if callable(reset):
        reset()
    obs, info = env.reset(seed=seed)
    if not follow:
        target = base.task.place_target
        sim.remove(PLACE_MARKER)
        sim.add_marker(PLACE_MARKER, (float(target[0]), float(target[1]), TABLE_TOP + 0.0006))
    limit = max_steps if max_steps is not None else getattr(base, "max_episode_steps", 200)
    steps = 0
    from tqdm import tqdm

    try:
        frames = [frame(0, info)]
        with tqdm(total=int(limit), desc=f"record {Path(path).name}", unit="step", file=sys.stderr,
                  disable=not progress, leave=False, dynamic_ncols=True, mininterval=1.0) as bar:
            for steps in range(1, int(limit) + 1):
                obs, _, terminated, truncated, info = env.step(policy(obs))
                bar.update(1)
                if steps % max(int(every), 1) == 0 or terminated or truncated:
                    frames.append(frame(steps, info))
                if terminated or truncated:
                    break
    finally:
        sim.remove(PLACE_MARKER)  # pictures only: the scene is as it was, whatever happened
    fps = float(base.metadata.get("render_fps", 20)) / max(int(every), 1)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, np.stack(frames), extension=".gif", duration=int(round(1000.0 / fps)), loop=0)
    return {**info, "frames": len(frames), "steps": steps}
