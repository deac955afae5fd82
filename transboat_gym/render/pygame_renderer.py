"""The pygame renderer: a :class:`Scene` in, an RGB frame (or a window) out.

``Renderer("rgb_array")`` returns ``(size_px, size_px, 3)`` uint8 frames, which is all that
``gymnasium.wrappers.RecordVideo`` needs; it draws off-screen and never opens a window (without
a display it sets ``SDL_VIDEODRIVER=dummy`` when unset, so nothing in SDL tries to find one).
``Renderer("human")`` draws into a window, paced to ``fps`` (an env's
``metadata["render_fps"]``), and returns ``None``; without a display it raises at once instead
of hanging. pygame is imported when a renderer is built, not when this module is: it is in the
``viz`` extra. The screen convention (x right, y down, psi clockwise) is in :mod:`.geometry`.
"""

from __future__ import annotations

import os
import sys
from enum import Enum
from typing import Any

import numpy as np

from ..dynamics.params import PAPER_PARAMS, TransBoatParams
from ..validation import as_float_array, check_finite
from .scene import Scene

__all__ = ["RENDER_MODES", "RenderMode", "Renderer"]

_INSTALL_HINT = 'rendering needs pygame: pip install "transboat-gym[viz]"'
_dummy_set_here = False  # True once this module set SDL_VIDEODRIVER=dummy itself


class RenderMode(str, Enum):
    """What :meth:`Renderer.render` does with a frame."""

    HUMAN = "human"
    RGB_ARRAY = "rgb_array"

    @classmethod
    def parse(cls, value: RenderMode | str) -> RenderMode:
        """``value`` as a mode, or a ``ValueError`` listing the valid ones."""
        try:
            return cls(value)
        except ValueError:
            valid = ", ".join(repr(m.value) for m in cls)
            raise ValueError(f"render_mode must be one of {valid}, got {value!r}") from None


RENDER_MODES = tuple(m.value for m in RenderMode)
"""The modes as strings, for an env's ``metadata["render_modes"]``."""


def _display_available() -> bool:
    """Whether a window can appear: X11 or Wayland on Linux and the BSDs; always elsewhere."""
    if sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def _check_pose(value: Any, name: str) -> np.ndarray:
    pose = as_float_array(value, name)
    if pose.shape != (3,):
        raise ValueError(
            f"{name} must have shape (3,) = [x, y, psi] in [m, m, rad], got {pose.shape}"
        )
    check_finite(pose, name)
    return pose


def _check_points(value: Any, width: int, name: str, layout: str) -> None:
    arr = as_float_array(value, name)
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{name} must have shape (K, {width}) = {layout}, got {arr.shape}")
    check_finite(arr, name)


def check_scene(scene: Scene) -> None:
    """Reject a scene the renderer cannot draw, naming the field (``ValueError``)."""
    if not isinstance(scene, Scene):
        raise ValueError(f"render() takes a transboat_gym.render.Scene, got {type(scene).__name__}")
    if not (np.isfinite(scene.pool_half_size_m) and scene.pool_half_size_m > 0):
        raise ValueError(f"scene.pool_half_size_m must be > 0 m, got {scene.pool_half_size_m}")
    for i, boat in enumerate(scene.boats):
        _check_pose(boat.pose, f"scene.boats[{i}].pose")
        thrust = as_float_array(boat.thrust_n, f"scene.boats[{i}].thrust_n")
        if thrust.shape != (4,):
            raise ValueError(
                f"scene.boats[{i}].thrust_n must have shape (4,) [N], got {thrust.shape}"
            )
        check_finite(thrust, f"scene.boats[{i}].thrust_n")
        if not (np.isfinite(boat.thrust_max_n) and boat.thrust_max_n > 0):
            raise ValueError(
                f"scene.boats[{i}].thrust_max_n must be > 0 N, got {boat.thrust_max_n}"
            )
        if not np.isfinite(boat.expansion_m):
            raise ValueError(f"scene.boats[{i}].expansion_m must be finite, got {boat.expansion_m}")
    for i, dock in enumerate(scene.docks):
        _check_pose(dock.pose, f"scene.docks[{i}].pose")
    for i, block in enumerate(scene.blocks):
        _check_pose(block.pose, f"scene.blocks[{i}].pose")
    if scene.reference_path is not None:
        _check_points(scene.reference_path, 2, "scene.reference_path", "[x, y] in m")
    if scene.reference_point is not None:
        point = as_float_array(scene.reference_point, "scene.reference_point")
        if point.shape != (2,):
            raise ValueError(f"scene.reference_point must have shape (2,) [m], got {point.shape}")
        check_finite(point, "scene.reference_point")
    if scene.targets is not None:
        _check_points(scene.targets, 3, "scene.targets", "[x, y, psi] in [m, m, rad]")
    if scene.bridge_slots is not None:
        _check_points(scene.bridge_slots, 3, "scene.bridge_slots", "[x, y, psi] in [m, m, rad]")


class Renderer:
    """Draws :class:`Scene` frames, top view of the pool, with pygame.

    Args:
        render_mode: ``"rgb_array"`` (return frames) or ``"human"`` (a window); a
            :class:`RenderMode` or its string.
        size_px: side of the square image [px], at least 64.
        fps: frame rate a ``"human"`` window is held to [1/s] (``metadata["render_fps"]``).
        params: the boat whose lever arm ``L(l)`` places the outriggers (Eq. 6).
        wave_scale_m: wave elevation drawn as full crest (``+``) or trough (``-``) [m].

    Raises:
        ValueError: a bad mode (the message lists the valid ones), size or rate.
        ImportError: pygame is not installed (install the ``viz`` extra).
        RuntimeError: ``"human"`` without a display.
    """

    def __init__(
        self,
        render_mode: RenderMode | str,
        size_px: int = 600,
        fps: float = 10,
        *,
        params: TransBoatParams = PAPER_PARAMS,
        wave_scale_m: float = 0.05,
    ) -> None:
        global _dummy_set_here
        self.render_mode = RenderMode.parse(render_mode)
        if isinstance(size_px, bool) or not isinstance(size_px, (int, np.integer)) or size_px < 64:
            raise ValueError(f"size_px must be an integer >= 64, got {size_px!r}")
        if not (np.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be > 0, got {fps!r}")
        if not (np.isfinite(wave_scale_m) and wave_scale_m > 0):
            raise ValueError(f"wave_scale_m must be > 0 m, got {wave_scale_m!r}")
        self.size_px = int(size_px)
        self.fps = float(fps)
        if self.render_mode is RenderMode.HUMAN:
            driver = os.environ.get("SDL_VIDEODRIVER")
            if not _display_available() and (driver is None or _dummy_set_here):
                raise RuntimeError(
                    'render_mode="human" needs a display, but DISPLAY and WAYLAND_DISPLAY are '
                    'unset. Headless, use render_mode="rgb_array" (e.g. with '
                    "gymnasium.wrappers.RecordVideo); to run the human path without a window, "
                    "set SDL_VIDEODRIVER=dummy yourself."
                )
        elif not _display_available() and "SDL_VIDEODRIVER" not in os.environ:
            os.environ["SDL_VIDEODRIVER"] = "dummy"
            _dummy_set_here = True
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        try:
            import pygame

            from .painter import Painter
        except ImportError as exc:
            raise ImportError(_INSTALL_HINT) from exc
        self._pg = pygame
        self._painter = Painter(
            self.size_px,
            lambda expansion: float(params.lever_arm(expansion)),
            (params.l_min_m, params.l_max_m),
            float(wave_scale_m),
        )
        self._canvas: Any = None
        self._window: Any = None
        self._clock: Any = None

    def render(self, scene: Scene) -> np.ndarray | None:
        """Draw ``scene``; ``(size_px, size_px, 3)`` uint8 in ``"rgb_array"``, else ``None``."""
        check_scene(scene)
        pg = self._pg
        if self._canvas is None:
            self._canvas = pg.Surface((self.size_px, self.size_px))
        self._painter.paint(self._canvas, scene)
        if self.render_mode is RenderMode.RGB_ARRAY:
            # tobytes is row-major RGB already; several times faster than surfarray's (x, y) copy.
            raw = pg.image.tobytes(self._canvas, "RGB")
            return np.frombuffer(raw, np.uint8).reshape(self.size_px, self.size_px, 3).copy()
        if self._window is None:
            try:
                pg.display.init()
                self._window = pg.display.set_mode((self.size_px, self.size_px))
            except pg.error as exc:
                raise RuntimeError(f'render_mode="human" could not open a window: {exc}') from exc
            pg.display.set_caption("TransBoat")
            self._clock = pg.time.Clock()
        self._window.blit(self._canvas, (0, 0))
        pg.event.pump()
        pg.display.flip()
        self._clock.tick(self.fps)
        return None

    def close(self) -> None:
        """Close the window (if any) and drop the buffers; safe to call twice. A later
        :meth:`render` starts afresh."""
        if self._window is not None:
            self._pg.display.quit()
        self._window = None
        self._clock = None
        self._canvas = None
