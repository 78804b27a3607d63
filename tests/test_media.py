"""Episode GIFs (:mod:`kgad.envs.media`): the overlay, the phase label, the followed camera and
the written GIF's size."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np

from kgad.envs import media
from kgad.envs.media import DEFAULT_SIZE, DEFAULT_VIEW, annotate, follow_view, overlay_text

CORNER = (slice(0, 30), slice(0, 120))  # rows, columns of the overlay's box


def _grey(height: int = 360, width: int = 480) -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.integers(90, 170, size=(height, width, 3), dtype=np.uint8)


def test_overlay_text():
    text = overlay_text(3, {"phase": "grasped", "grip_force": 41.0, "peak_force": 45.25})
    assert text.splitlines() == ["step 3  grasped", "grip 41.0 N  peak 45.2 N"]
    assert overlay_text(0, {}).splitlines() == ["step 0  -", "grip - N"]


def test_annotate_marks_top_left_only():
    frame = _grey()
    before = frame.copy()
    out = annotate(frame, step=3, info={"grasped": True, "grip_force": 41.0, "peak_force": 45.0})
    assert out.shape == frame.shape and out.dtype == np.uint8
    assert np.array_equal(frame, before)  # input untouched
    diff = np.abs(out.astype(int) - frame.astype(int)).sum(axis=2)
    assert (diff[CORNER] > 0).mean() > 0.5  # the dark box covers the corner
    assert out[CORNER].max() > 200  # white text on it
    h, w = frame.shape[:2]
    assert np.array_equal(out[h // 2 :, w // 2 :], frame[h // 2 :, w // 2 :])  # the rest untouched


def test_annotate_text_depends_on_info():
    frame = _grey()
    a = annotate(frame, step=1, info={"grip_force": 0.0})
    b = annotate(frame, step=1, info={"grip_force": 80.0, "lifted": True})
    assert not np.array_equal(a[CORNER], b[CORNER])


def test_follow_view_targets_midpoint_and_takes_overrides():
    base = SimpleNamespace(
        object=SimpleNamespace(pose_quat=lambda: ((0.6, 0.0, 0.04), (0.0, 0.0, 0.0, 1.0))),
        robot=SimpleNamespace(tcp_pose=lambda: ((0.6, 0.1, 0.24), (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0))),
    )
    env = SimpleNamespace(unwrapped=base)
    view = follow_view(env)
    assert np.allclose(view["target"], (0.6, 0.05, 0.14))
    assert {k: view[k] for k in DEFAULT_VIEW} == DEFAULT_VIEW
    assert 0.35 <= view["distance"] <= 0.45
    view = follow_view(env, {"target": (0.0, 0.0, 0.0), "yaw": 90.0})
    assert view["target"] == (0.0, 0.0, 0.0) and view["yaw"] == 90.0


def _make_env() -> Any:
    from kgad.design import Design
    from kgad.envs import GraspEnv
    from kgad.facts import ObjectSpec

    spec = ObjectSpec("Cube", "box", (0.08, 0.08, 0.08), 1.5)
    design = Design(length=0.06, force=80.0, friction=0.5, stroke=0.10)
    from kgad import kg

    facts = kg.gripper_facts(kg.load_graph(), "cube")
    return GraspEnv(task="cube", design=design, object_spec=spec, facts=facts, max_episode_steps=20, arm="floating")


def test_record_gif_size_and_overlay(tmp_path, monkeypatch):
    import imageio.v3 as iio

    pairs: list[tuple[np.ndarray, np.ndarray]] = []

    def spy(frame: np.ndarray, step: int, info: Any) -> np.ndarray:
        out = annotate(frame, step, info)
        pairs.append((frame.copy(), out))
        return out

    monkeypatch.setattr(media, "annotate", spy)
    env = _make_env()
    try:
        info = media.record_gif(
            env, lambda obs: np.zeros(5, dtype=np.float32), tmp_path / "ep.gif", seed=0, every=2, max_steps=6
        )
    finally:
        env.close()
    assert info["steps"] == 6 and info["frames"] == 4 == len(pairs)
    assert "grip_force" in info
    frames = iio.imread(tmp_path / "ep.gif")
    width, height = DEFAULT_SIZE
    assert frames.shape[0] == info["frames"]
    assert frames.shape[1] >= 360 and frames.shape[2] >= 480 and (width, height) == (480, 360)
    raw, annotated = pairs[0]
    assert raw.shape == (360, 480, 3) and raw.std() > 5  # a real render, not blank
    assert not np.array_equal(raw[CORNER], annotated[CORNER])
    # The GIF (palette-quantised) carries the overlay: its corner is nearer the annotated frame.
    gif = frames[0, :, :, :3].astype(int)
    near = np.abs(gif[CORNER] - annotated[CORNER].astype(int)).mean()
    far = np.abs(gif[CORNER] - raw[CORNER].astype(int)).mean()
    assert near < far


def test_the_task_view_is_fixed_on_area_and_place_target_which_is_marked_then_removed(tmp_path):
    """The default GIF camera does not move with the gripper (the lift and carry read as motion);
    it frames the area's centre and the place target; the target's disc is in the frames and gone
    from the scene afterwards."""
    env = _make_env()
    try:
        env.reset(seed=0)
        task = env.unwrapped.task
        view = media.task_view(env)
        assert np.allclose(view["target"][:2], 0.5 * (np.array(task.centre) + task.place_target[:2]))
        assert view["target"][2] == task.top + 0.5 * task.lift_height
        bodies = dict(env.unwrapped.sim.bodies)
        seen: list[bool] = []
        original = env.unwrapped.sim.render

        def render(**kw: Any) -> np.ndarray:
            seen.append(media.PLACE_MARKER in env.unwrapped.sim.bodies and kw["target"] == view["target"])
            return original(**kw)

        env.unwrapped.sim.render = render  # type: ignore[method-assign]
        media.record_gif(env, lambda obs: np.array([0, 0, 1, 0, 0], dtype=np.float32), tmp_path / "ep.gif",
                         seed=0, every=1, max_steps=4)
        assert seen and all(seen)  # every frame: the same fixed view, the target marked
        assert env.unwrapped.sim.bodies == bodies  # the marker is gone: pictures change no physics
    finally:
        env.close()


def test_the_follow_camera_keeps_its_own_close_up_unless_sim_camera_sets_a_value():
    from kgad.pipeline.cell import gif_view
    from kgad.pipeline.config import CameraConfig

    assert gif_view(CameraConfig(follow=True)) == {"follow": True, "camera": {}}  # DEFAULT_VIEW then applies
    assert gif_view(CameraConfig(yaw=30.0)) == {"follow": False, "camera": {"yaw": 30.0}}
