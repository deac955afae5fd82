"""Ziegler-Nichols tuning on the simulator: the ultimate gain bounds a sustained oscillation,
its period is the measured one (and the mass-spring period of the loop), the classic rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.tuning import Axis, _oscillation, _simulate, main, ziegler_nichols
from transboat_gym.dynamics.params import PAPER_PARAMS


@pytest.mark.parametrize(
    ("form", "axis", "mass"),
    [("contracted", "longitudinal", "m1"), ("expanded", "lateral", "m2"),
     ("contracted", "rotational", "m3")],
)  # fmt: skip
def test_gains_are_finite_positive_and_follow_the_classic_rules(form, axis, mass):
    zn = ziegler_nichols(form=form, axis=axis)
    values = (zn.k_u, zn.t_u, zn.kp, zn.t_i, zn.t_d, *zn.parallel)
    assert all(math.isfinite(v) and v > 0 for v in values)
    assert zn.kp == pytest.approx(0.6 * zn.k_u)
    assert zn.t_i == pytest.approx(zn.t_u / 2) and zn.t_d == pytest.approx(zn.t_u / 8)
    assert zn.table_row == (zn.kp, zn.t_i, zn.t_d)
    # the period is that of the measured oscillation: several, nearly equal cycles
    periods = np.array(zn.oscillation_periods)
    assert len(periods) >= 3 and periods.std() < 0.05 * periods.mean()
    assert zn.t_u == pytest.approx(periods.mean())
    # lightly damped at K_u: the loop's natural period 2 pi sqrt(m / K_u) (m from Table II)
    l = 0.0 if form == "contracted" else 0.5
    m = float(getattr(PAPER_PARAMS.hydro(l), mass))
    assert zn.t_u == pytest.approx(2 * math.pi * math.sqrt(m / zn.k_u), rel=0.05)


def test_k_u_separates_decaying_from_sustained_responses():
    zn = ziegler_nichols(axis="longitudinal")
    kps = np.array([0.7, 0.97, 1.0, 1.3]) * zn.k_u
    resp, dt = _simulate("TransBoat/Tracking-v0", "contracted", Axis.LONGITUDINAL, kps, 0.1,
                         40.0, 0, {})  # fmt: skip
    sustained = [_oscillation(r, dt, 0.1)[0] for r in resp]
    assert sustained == [False, False, True, True]
    late = np.ptp(resp[0][-100:])
    assert late < 0.05 * np.ptp(resp[0][:100])  # 0.7 K_u: it settles


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="unknown axis 'yaw'; valid ones are: longitudinal"):
        ziegler_nichols(axis="yaw")
    with pytest.raises(ValueError, match="no K_P in"):
        ziegler_nichols(kp_range=(1.0, 10.0), n_gains=4, axis="longitudinal")
    with pytest.raises(ValueError, match="kp_range"):
        ziegler_nichols(kp_range=(10.0, 1.0))
    with pytest.raises(ValueError, match="fixed form"):
        ziegler_nichols(form="free")
    with pytest.raises(ValueError, match="unknown boat option 'trajectory'"):
        ziegler_nichols(trajectory="square")
    with pytest.raises(ValueError, match="unknown env_id"):
        ziegler_nichols(env_id="CartPole-v1")


def test_cli_prints_the_gains_beside_table_iii(capsys):
    assert main(["--form", "expanded"]) == 0
    out = capsys.readouterr().out
    assert "form expanded" in out and "Table III" in out
    rows = [line for line in out.splitlines() if line.split()[:1] in (["longitudinal"],
            ["lateral"], ["rotational"])]  # fmt: skip
    assert len(rows) == 3
    assert "433.0" in rows[0] and "107.0" in rows[2]  # Table III's expanded K_P
