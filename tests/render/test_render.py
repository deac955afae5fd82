"""The renderer: frame format, the screen convention, what each scene part changes, headless use.

The renderer's own tests: the headless cases set its private ``_dummy_set_here`` flag."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from transboat_gym.dynamics.params import PAPER_PARAMS
from transboat_gym.render import (
    RENDER_MODES,
    BlockView,
    BoatView,
    Renderer,
    Scene,
    ScreenFrame,
)
from transboat_gym.render import pygame_renderer as pr
from transboat_gym.render.style import PALETTE

SIZE = 300


@pytest.fixture(scope="module")
def pygame():
    return pytest.importorskip("pygame")


@pytest.fixture(scope="module")
def renderer(pygame):
    r = Renderer("rgb_array", size_px=SIZE)
    yield r
    r.close()


def boat(x=0.0, y=0.0, psi=0.0, expansion=0.5, **kw) -> BoatView:
    return BoatView(pose=np.array([x, y, psi]), expansion_m=expansion, **kw)


def scene(*boats: BoatView, **kw) -> Scene:
    return Scene(time_s=1.0, boats=boats, **kw)


def changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(K, 2)`` ``[row, col]`` of the pixels that differ."""
    return np.argwhere((a != b).any(axis=-1))


def colour_pixels(img: np.ndarray, rgb: tuple[int, int, int]) -> np.ndarray:
    return np.argwhere((img == np.array(rgb, dtype=np.uint8)).all(axis=-1))


FRAME = ScreenFrame.fit(SIZE, 3.0)


def px(xy) -> np.ndarray:
    """Pool point -> ``[row, col]``, the order ``np.argwhere`` gives."""
    c = FRAME.to_px(np.asarray(xy, dtype=float))
    return np.array([c[1], c[0]])


# --- the screen map (no pygame) -------------------------------------------------------------------


def test_screen_frame_puts_plus_x_right_and_plus_y_down():
    f = ScreenFrame.fit(600, 3.0)
    m = f.margin_px
    np.testing.assert_allclose(f.to_px([-3.0, -3.0]), [m, m])  # top-left corner
    np.testing.assert_allclose(f.to_px([3.0, 3.0]), [600 - m, 600 - m])
    np.testing.assert_allclose(f.to_px([0.0, 0.0]), [300, 300])
    assert f.to_px([1.0, 0.0])[0] > 300 and f.to_px([0.0, 1.0])[1] > 300
    pts = np.random.default_rng(0).uniform(-3, 3, (10, 2))
    np.testing.assert_allclose(f.to_m(f.to_px(pts)), pts, atol=1e-12)


def test_import_does_not_load_pygame():
    code = "import sys, transboat_gym.render; assert 'pygame' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# --- frame format and API -------------------------------------------------------------------------


def test_rgb_array_frame_is_size_by_size_uint8(pygame):
    r = Renderer("rgb_array")
    img = r.render(scene(boat()))
    r.close()
    assert img.shape == (600, 600, 3) and img.dtype == np.uint8
    assert img.flags.c_contiguous and img.flags.writeable
    assert RENDER_MODES == ("human", "rgb_array")


def test_equal_scenes_give_equal_frames(renderer, pygame):
    a = scene(boat(0.3, -0.2, 0.7, thrust_n=np.array([5.0, -3.0, 1.0, 20.0])), text=("hi",))
    b = scene(boat(-1.0, 1.0, 2.0, expansion=0.0))
    first = renderer.render(a)
    renderer.render(b)  # nothing of b may leak into the next frame
    assert np.array_equal(renderer.render(a), first)
    other = Renderer("rgb_array", size_px=SIZE)
    assert np.array_equal(other.render(a), first)
    other.close()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"render_mode": "rgb"}, "'human', 'rgb_array'"),
        ({"render_mode": None}, "'human', 'rgb_array'"),
        ({"render_mode": "rgb_array", "size_px": 10}, "size_px"),
        ({"render_mode": "rgb_array", "fps": 0}, "fps"),
        ({"render_mode": "rgb_array", "wave_scale_m": -1.0}, "wave_scale_m"),
    ],
)
def test_bad_arguments_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Renderer(**kwargs)


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"boats": (BoatView(np.zeros(2), 0.0),)}, r"boats\[0\]\.pose"),
        ({"boats": (boat(thrust_n=np.array([0.0, np.nan, 0.0, 0.0])),)}, "thrust_n"),
        ({"reference_path": np.zeros((5, 3))}, "reference_path"),
        ({"targets": np.zeros((2, 2))}, "targets"),
        ({"pool_half_size_m": 0.0}, "pool_half_size_m"),
    ],
)
def test_bad_scene_names_the_field(renderer, bad, match):
    kw = {"time_s": 0.0, "boats": (boat(),), **bad}
    with pytest.raises(ValueError, match=match):
        renderer.render(Scene(**kw))
    with pytest.raises(ValueError, match="Scene"):
        renderer.render("not a scene")


def test_close_is_idempotent_and_render_starts_afresh(pygame):
    r = Renderer("rgb_array", size_px=128)
    first = r.render(scene(boat()))
    r.close()
    r.close()
    assert np.array_equal(r.render(scene(boat())), first)
    r.close()


def test_missing_pygame_names_the_extra(monkeypatch):
    for name in ("pygame", "pygame.gfxdraw"):
        monkeypatch.setitem(sys.modules, name, None)
    for name in ("transboat_gym.render.painter", "transboat_gym.render.text"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    with pytest.raises(ImportError, match=r'pip install "transboat-gym\[viz\]"'):
        Renderer("rgb_array")


def test_frames_without_the_font_module_still_draw(pygame, monkeypatch):
    def broken() -> None:
        raise NotImplementedError("font module not available")

    with_text = Renderer("rgb_array", size_px=SIZE).render(scene(boat(), text=("status",)))
    monkeypatch.setattr(pygame.font, "init", broken)
    r = Renderer("rgb_array", size_px=SIZE)
    img = r.render(scene(boat(), text=("status",)))
    assert img.shape == (SIZE, SIZE, 3)
    top_left = (slice(0, SIZE // 6), slice(0, SIZE // 3))  # where the overlay would be
    assert not np.array_equal(img[top_left], with_text[top_left])


# --- headless and human mode ----------------------------------------------------------------------


def _no_display(monkeypatch) -> None:
    for var in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setattr(pr, "_dummy_set_here", False)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="display detection is X11/Wayland")
def test_rgb_array_headless_sets_dummy_driver_and_opens_no_window(pygame, monkeypatch):
    import os

    _no_display(monkeypatch)
    r = Renderer("rgb_array", size_px=96)
    assert os.environ["SDL_VIDEODRIVER"] == "dummy"
    assert r.render(scene(boat())).shape == (96, 96, 3)
    assert pygame.display.get_surface() is None
    r.close()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="display detection is X11/Wayland")
def test_human_without_display_raises_instead_of_hanging(pygame, monkeypatch):
    _no_display(monkeypatch)
    with pytest.raises(RuntimeError, match="needs a display"):
        Renderer("human")
    Renderer("rgb_array", size_px=64)  # sets SDL_VIDEODRIVER=dummy itself ...
    with pytest.raises(RuntimeError, match="needs a display"):
        Renderer("human")  # ... which must not pass for a display


def test_human_mode_draws_to_a_window_and_returns_none(pygame, monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # the user's choice: a window nobody sees
    monkeypatch.setattr(pr, "_dummy_set_here", False)
    r = Renderer("human", size_px=80, fps=1000)
    assert r.render(scene(boat())) is None
    assert pygame.display.get_surface().get_size() == (80, 80)
    r.close()
    r.close()
    assert pygame.display.get_surface() is None


def test_gymnasium_frame_consumers(pygame, tmp_path):
    gym = pytest.importorskip("gymnasium")

    class Toy(gym.Env):
        metadata = {"render_modes": list(RENDER_MODES), "render_fps": 10}

        def __init__(self):
            self.render_mode = "rgb_array"
            self.observation_space = gym.spaces.Box(-5, 5, (2,))
            self.action_space = gym.spaces.Box(-1, 1, (2,))
            self._viewer = Renderer("rgb_array", size_px=64)
            self._xy = np.zeros(2, dtype=np.float32)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self._xy[:] = 0
            return self._xy.copy(), {}

        def step(self, action):
            self._xy += 0.2 * np.asarray(action, dtype=np.float32)
            return self._xy.copy(), 0.0, False, False, {}

        def render(self):
            return self._viewer.render(scene(boat(*self._xy)))

        def close(self):
            self._viewer.close()

    env = gym.wrappers.RenderCollection(Toy())
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.array([1.0, 0.5]))
    frames = env.render()
    assert len(frames) == 4 and all(f.shape == (64, 64, 3) for f in frames)
    assert not np.array_equal(frames[0], frames[-1])
    env.close()
    pytest.importorskip("moviepy")
    env = gym.wrappers.RecordVideo(Toy(), str(tmp_path / "video"), disable_logger=True)
    env.reset(seed=0)
    for _ in range(4):
        env.step(np.array([1.0, 0.0]))
    env.close()
    assert list((tmp_path / "video").glob("*.mp4"))


# --- what the frame shows -------------------------------------------------------------------------


def test_expanded_boat_reaches_l_further_on_every_side(renderer):
    empty = renderer.render(scene())
    s = FRAME.px_per_m
    heights = {}
    for e in (0.0, 0.5):
        diff = changed(renderer.render(scene(boat(expansion=e))), empty)
        heights[e] = np.ptp(diff[:, 0]) + 1  # port outrigger tip to starboard tip [px]
        L = float(PAPER_PARAMS.lever_arm(e))
        assert heights[e] == pytest.approx(2 * (L + 0.15) * s, abs=3)
    assert heights[0.5] - heights[0.0] == pytest.approx(2 * 0.5 * s, abs=3)
    covered = {e: len(changed(renderer.render(scene(boat(expansion=e))), empty)) for e in (0, 0.5)}
    assert covered[0.5] > 1.15 * covered[0.0]


@pytest.mark.parametrize(("x", "y"), [(-1.8, 0.0), (1.8, 0.0), (0.0, -1.8), (0.0, 1.8)])
def test_boat_position_selects_the_half(renderer, x, y):
    diff = changed(renderer.render(scene(boat(x, y, expansion=0.0))), renderer.render(scene()))
    centre = SIZE / 2
    if x:
        assert (np.sign(diff[:, 1] - centre) == np.sign(x)).all()  # +x is right
    else:
        assert (np.sign(diff[:, 0] - centre) == np.sign(y)).all()  # +y is down


@pytest.mark.parametrize("psi", [0.0, np.pi / 4, np.pi / 2, 2.5, -1.0])
def test_heading_marker_turns_from_plus_x_toward_plus_y(renderer, psi):
    img = renderer.render(scene(boat(0.5, -0.5, psi)))
    marker = colour_pixels(img, PALETTE.heading)
    assert len(marker) > 20
    d = marker.mean(axis=0) - px([0.5, -0.5])
    assert np.arctan2(d[0], d[1]) == pytest.approx(psi, abs=np.deg2rad(8))


# thruster k sits at body side SIDES[k] * L and pushes along PUSH[k] (Eq. 6's layout)
SIDES = [(-1, 0), (0, 1), (1, 0), (0, -1)]
PUSH = [(0, 1), (1, 0), (0, 1), (1, 0)]


@pytest.mark.parametrize("k", range(4))
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_thrust_arrow_starts_at_its_thruster_and_points_its_way(renderer, k, sign):
    psi = 0.3
    pose = np.array([0.2, 0.1, psi])
    rot = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
    L = float(PAPER_PARAMS.lever_arm(0.5))
    at = pose[:2] + rot @ (np.array(SIDES[k]) * L)
    push = rot @ np.array(PUSH[k]) * sign
    thrust = np.zeros(4)
    thrust[k] = sign * 20.0
    idle = renderer.render(scene(boat(*pose)))
    img = renderer.render(scene(boat(*pose, thrust_n=thrust)))
    diff = changed(img, idle)
    assert len(diff) > 30
    rel = (diff[:, ::-1] - FRAME.to_px(at)) / FRAME.px_per_m  # [m] from the thruster, (x, y)
    along, across = rel @ push, rel @ np.array([-push[1], push[0]])
    assert (
        np.abs(across).max() < 0.12
        and along.min() > -0.05
        and along.max() == pytest.approx(0.6, abs=0.05)
    )  # full thrust: a 0.6 m arrow
    colour = PALETTE.thrust_forward if sign > 0 else PALETTE.thrust_reverse
    assert len(colour_pixels(img, colour)) > 10


def test_magnet_and_docked_indicators(renderer):
    off = renderer.render(scene(boat()))
    on = renderer.render(scene(boat(magnet_on=True)))
    magnet = colour_pixels(on, PALETTE.magnet_on)
    assert len(magnet) > 5 and len(colour_pixels(off, PALETTE.magnet_on)) == 0
    bow_tip = float(PAPER_PARAMS.lever_arm(0.5)) + 0.15
    assert (magnet[:, 1] > px([bow_tip, 0.0])[1] - 2).all()  # on the bow outrigger's tip
    docked = renderer.render(scene(boat(docked=True)))
    assert len(colour_pixels(docked, PALETTE.docked)) > 50
    assert len(colour_pixels(off, PALETTE.docked)) == 0


def test_blocks_are_coloured_by_state(renderer):
    pose = np.array([-1.5, 1.5, 0.4])
    for state, colour in [
        ({}, PALETTE.block_free),
        ({"carried": True}, PALETTE.block_carried),
        ({"attached": True}, PALETTE.block_attached),
    ]:
        img = renderer.render(scene(blocks=(BlockView(pose, (0.6, 0.3), **state),)))
        r, c = np.rint(px(pose[:2])).astype(int)
        assert tuple(img[r, c]) == colour


def test_closed_reference_draws_the_closing_side(renderer):
    square = np.array([[1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0]])
    r, c = np.rint(px([0.0, -1.0])).astype(int)  # middle of the last-to-first side
    patch = (slice(r - 2, r + 3), slice(c - 2, c + 3))
    open_ = renderer.render(scene(reference_path=square))
    closed = renderer.render(scene(reference_path=square, reference_closed=True))
    assert len(colour_pixels(closed[patch], PALETTE.reference)) > 0
    assert len(colour_pixels(open_[patch], PALETTE.reference)) == 0


def test_targets_and_reference_point_are_drawn_where_they_are(renderer):
    empty = renderer.render(scene())
    img = renderer.render(scene(targets=np.array([[1.5, 1.5, 0.0]]), target_labels=("R0",)))
    diff = changed(img, empty)
    assert np.linalg.norm(diff - px([1.5, 1.5]), axis=1).min() < 2
    dot = renderer.render(scene(reference_point=np.array([-1.0, 2.0])))
    assert np.abs(changed(dot, empty) - px([-1.0, 2.0])).max() < 0.12 * FRAME.px_per_m


def test_wave_shading_follows_the_elevation(renderer):
    calm = renderer.render(scene())
    flat = renderer.render(scene(wave_elevation=lambda x, y: np.zeros_like(x)))
    assert np.array_equal(flat, calm)  # eta = 0 is the calm shade exactly
    lo, hi = FRAME.margin_px + 5, SIZE - FRAME.margin_px - 5
    mid = SIZE // 2
    east = renderer.render(scene(wave_elevation=lambda x, y: 0.04 * np.tanh(3 * x)))
    assert not np.array_equal(east, calm)
    west_half, east_half = east[lo:hi, lo : mid - 10], east[lo:hi, mid + 10 : hi]
    assert east_half.mean() > west_half.mean() + 20  # a crest where x > 0: screen right
    south = renderer.render(scene(wave_elevation=lambda x, y: 0.04 * np.tanh(3 * y)))
    assert south[mid + 10 : hi, lo:hi].mean() > south[lo : mid - 10, lo:hi].mean() + 20  # y down
