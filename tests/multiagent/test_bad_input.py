"""Bad input to construction_v0 is a ValueError that says what is allowed."""

from __future__ import annotations

import pytest

pytest.importorskip("pettingzoo")

from transboat_gym.multiagent import construction_v0
from transboat_gym.multiagent.contact import ContactParams
from transboat_gym.multiagent.layout import ConstructionDesign


@pytest.mark.parametrize("k", [0, -1, 9])
def test_n_boats_out_of_range(k):
    with pytest.raises(ValueError, match=r"n_boats=.*allowed: 1\.\.8"):
        construction_v0.parallel_env(n_boats=k)


@pytest.mark.parametrize("k", [2.0, "2", True, None])
def test_n_boats_not_an_integer(k):
    with pytest.raises(ValueError, match="n_boats must be an integer"):
        construction_v0.parallel_env(n_boats=k)


def test_more_boats_than_the_pool_holds():
    with pytest.raises(ValueError, match=r"does not fit.*holds at most \d+.*allowed: n_boats in"):
        construction_v0.parallel_env(n_boats=4, form="expanded")


@pytest.mark.parametrize("layout", ["tower", "", None, 3, "Bridge"])
def test_malformed_layout(layout):
    with pytest.raises(ValueError, match=r"valid ones are: bridge, platform"):
        construction_v0.parallel_env(layout=layout)


def test_platform_needs_a_multiple_of_its_rows():
    with pytest.raises(ValueError, match=r"multiple of 2.*allowed: 2, 4, 6"):
        construction_v0.parallel_env(n_blocks=5, layout="platform")


def test_structure_must_fit_the_pool():
    with pytest.raises(ValueError, match=r"does not fit the pool.*slot"):
        construction_v0.parallel_env(n_blocks=24, layout="bridge")


def test_n_blocks_positive():
    with pytest.raises(ValueError, match=r"n_blocks=0 .*allowed: >= 1"):
        construction_v0.parallel_env(n_blocks=0)


def test_unknown_option_lists_the_valid_ones():
    with pytest.raises(ValueError, match=r"unknown construction_v0 option 'sea_state'.*contact"):
        construction_v0.parallel_env(sea_state="turbulent")


def test_bad_design_and_contact():
    with pytest.raises(ValueError, match="platform_rows must be a positive integer"):
        ConstructionDesign(platform_rows=0)
    with pytest.raises(ValueError, match=r"restitution must lie in \[0, 1\]"):
        ContactParams(restitution=1.5)
    with pytest.raises(ValueError, match="design must be a"):
        construction_v0.parallel_env(design="big")


def test_bad_actions():
    env = construction_v0.parallel_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"must have shape \(5,\)"):
        env.step({"boat_0": [0.0] * 4})
    with pytest.raises(ValueError, match="not live"):
        env.step({"boat_7": [0.0] * 5})
    with pytest.raises(ValueError, match="finite"):
        env.step({"boat_0": [float("nan")] * 5})
