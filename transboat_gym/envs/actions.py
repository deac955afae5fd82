"""Decoding the normalised action into the step's command: thruster forces, an expansion
set-point and the magnet.

Scale (documented in every env's Action Space table): a thruster entry ``a`` in ``[-1, 1]``
asks for ``a * f_max_i`` when ``a >= 0`` and ``a * |f_min_i|`` when ``a < 0``, where
``f_max_i, f_min_i`` are thruster ``i``'s measured plateaus (``dynamics.propulsion``), so ``+-1`` is
full thrust either way. The expansion entry maps ``[-1, 1]`` linearly onto ``[0, 0.5]`` m, the
magnet entry switches on for ``a > 0``. Entries outside ``[-1, 1]`` are clipped to it (SB3's
policies clip or squash to the bounds anyway); a NaN or inf is an error.

The order of a step (``docs/design/backends.md``): the action is checked and decoded here, once,
for every backend; the backend advances the boats (the servo following the set-point is part
of the boat, :func:`servo_expansion` in simulation); the clock advances (:func:`tick`) only
after the backend's step succeeded, so a rejected action or a failed step changes nothing.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

__all__ = ["check_action_batch", "decode_actions", "non_finite_error", "servo_expansion", "tick"]


@njit(cache=True, error_model="numpy")
def decode_actions(action, f_pos, f_neg, exp_col, mag_col, out_clipped, out_f, out_l, out_mag):
    """Clip ``action (N, A)`` (float64, or float32: each entry widens exactly) into
    ``out_clipped`` and write the command: forces ``out_f (4, N)``
    [N], the expansion set-point ``out_l (N,)`` [m] from column ``exp_col`` and the magnet
    ``out_mag (N,)`` (bool) from column ``mag_col`` (a column of ``-1``: none, its output is left
    as it is).

    Returns the number of non-finite entries of ``action``; when it is not 0 nothing is written
    (the caller raises, and the envs stay as they were).
    """
    n, m = action.shape
    bad = 0
    for i in range(n):
        for a in range(m):
            if not np.isfinite(action[i, a]):
                bad += 1
    if bad:
        return bad
    for i in range(n):
        for a in range(m):
            v = min(max(action[i, a], -1.0), 1.0)
            out_clipped[i, a] = v
            if a < 4:
                out_f[a, i] = v * f_pos[a] if v >= 0.0 else v * f_neg[a]
            elif a == exp_col:
                out_l[i] = 0.25 * (v + 1.0)
            elif a == mag_col:
                out_mag[i] = v > 0.0
    return 0


@njit(cache=True)
def tick(t, steps, dt):
    """Advance each env's clock after a step: ``t (N,) += dt`` [s], ``steps (N,) += 1``."""
    for i in range(t.shape[0]):
        t[i] += dt
        steps[i] += 1


_F64 = np.dtype(np.float64)
_F32 = np.dtype(np.float32)


def check_action_batch(
    action: Any, n_env: int, n_act: int, *, keep_float32: bool = False
) -> np.ndarray:
    """``action`` as float64 ``(n_env, n_act)``, or a ``ValueError`` saying what is wrong.

    ``keep_float32``: a float32 array (what SB3's policies give) is returned as float32, not
    widened; :func:`decode_actions` reads either, widening each entry exactly, so the command
    is the same. A C-contiguous array of the right shape and dtype is returned as it is (viewed
    as ``(1, n_act)`` for a single env): this runs on every step.
    """
    if type(action) is np.ndarray and action.flags.c_contiguous:
        dtype = action.dtype
        if dtype is _F64 or (keep_float32 and dtype is _F32):
            shape = action.shape
            if shape == (n_env, n_act):
                return action
            if n_env == 1 and shape == (n_act,):
                return action[None]
    try:
        arr = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"action must be numeric, got {type(action).__name__}") from None
    want = (n_env, n_act)
    if arr.shape != want:
        if n_env == 1 and arr.shape == (n_act,):
            arr = arr.reshape(want)
        else:
            raise ValueError(
                f"action must have shape {want if n_env > 1 else (n_act,)}, got {arr.shape}"
            )
    return arr


def non_finite_error(action: np.ndarray) -> ValueError:
    """The error for an ``action`` that :func:`decode_actions` rejected: the first bad entry."""
    bad = np.argwhere(~np.isfinite(action))[0]
    return ValueError(
        f"action must be finite, got {action[tuple(bad)]} at index {tuple(int(i) for i in bad)}"
    )


@njit(cache=True, error_model="numpy")
def servo_expansion(l_cmd, l, max_step, l_mid):
    """The expansion set-point ``l_cmd (N,)`` [m] followed at the servo's rate.

    ``l`` moves by at most ``max_step`` [m] per step (the rule of
    ``dynamics.mechanism.rate_limit``, which a test holds this equal to). Updates ``l (N,)`` in
    place and writes the step's mean expansion into ``l_mid (N,)``.
    """
    for i in range(l.shape[0]):
        cmd = l_cmd[i]
        d = cmd - l[i]
        new = cmd if abs(d) <= max_step else l[i] + (max_step if d > 0 else -max_step)
        l_mid[i] = 0.5 * (l[i] + new)
        l[i] = new
