"""Suites and the policy registry: built-ins, YAML files, agents, and clear errors."""

from __future__ import annotations

import json
import sys
import types

import pytest

from transboat_bench import registry, suite_file, suites


def write(tmp_path, text, name="mine.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_the_paper_suite_is_the_papers_experiments():
    suite = suite_file.get_suite("paper")
    specs = suites.expand(suite)
    docking = [s for s in specs if s.kind == "docking" and s.policy == "nmpc"]
    assert len(docking) == 2 * 2 * 20  # forms x seas x 20 repetitions
    for agent in {s.policy for s in specs if s.kind == "docking"} - {"nmpc"}:
        rows = [s for s in specs if s.policy == agent]  # a shipped agent: its own form only
        assert len(rows) == 2 * 20 and {s.form for s in rows} == {registry.agent_form(agent)}
    assert {(s.form, s.sea) for s in docking} == {
        (f, w) for f in ("contracted", "expanded") for w in ("calm", "turbulent")
    }
    tracking = {s.task for s in specs if s.kind == "tracking"}
    assert tracking == {"tracking-circle", "tracking-square", "tracking-hourglass"}
    bridge = [s for s in specs if s.kind == "bridge"]
    assert bridge and all(dict(s.options)["n_blocks"] == 6 and s.form == "free" for s in bridge)
    assert len({s.id for s in specs}) == len(specs)


def test_without_shipped_agents_the_agent_rows_are_skipped_with_a_note(monkeypatch):
    monkeypatch.setattr(registry, "available_agents", lambda: [])
    suite = suite_file.get_suite("paper")
    assert all(suites.SHIPPED_AGENT not in t.policies for t in suite.tasks)
    assert any("no shipped agent" in n for n in suite.notes)


def test_shipped_agents_join_the_tasks_they_were_trained_for(monkeypatch):
    monkeypatch.setattr(
        registry, "available_agents", lambda: ["sac-tracking-contracted", "ppo-docking"]
    )
    suite = suite_file.get_suite("paper")
    for t in suite.tasks:
        assert ("sac-tracking-contracted" in t.policies) == (t.kind == "tracking")
        assert ("ppo-docking" in t.policies) == (t.kind == "docking")
    assert not suite.notes
    plain = suites.config_hash(suites.resolve_agents(suites.BUILTIN_SUITES["quick"]()))
    assert suites.config_hash(suite) != plain


def test_episode_ids_are_stable_and_name_every_field():
    spec = suites.expand(suite_file.get_suite("quick"))[0]
    assert json.loads(spec.id) == [spec.suite, spec.task, spec.policy, spec.form, spec.sea,
                                   spec.seed]  # fmt: skip
    assert suites.expand(suite_file.get_suite("quick"))[0].id == spec.id


def test_a_yaml_suite_parses(tmp_path):
    path = write(
        tmp_path,
        """
name: mine
tasks:
  - name: fig8
    env: TransBoat/Tracking-v0
    options: {trajectory: circle, fidelity: realistic}
    policies: [pid, zero]
    forms: [expanded]
    episodes: 3
    max_episode_steps: 200
  - env: docking
    policies: [nmpc]
    seas: [calm, turbulent]
    seeds: [4, 9]
""",
    )
    suite = suite_file.get_suite(path)
    assert suite.name == "mine"
    a, b = suite.tasks
    assert (a.name, a.kind, a.seeds, a.max_episode_steps) == ("fig8", "tracking", (0, 1, 2), 200)
    assert dict(a.options) == {"trajectory": "circle", "fidelity": "realistic"}
    assert (b.name, b.forms, b.seeds) == ("docking", ("contracted",), (4, 9))
    assert len(suites.expand(suite)) == 2 * 3 + 2 * 2


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("tasks: [env: tracking, policies: [pid]\n", "not valid YAML"),
        ("- just a list\n", "must hold a mapping"),
        ("tasks: []\n", "tasks must be a non-empty list"),
        ("tasks:\n  - env: sailing\n    policies: [pid]\n", "unknown env 'sailing'; valid"),
        ("tasks:\n  - env: tracking\n    policy: [pid]\n", "unknown key.*valid ones are"),
        ("tasks:\n  - env: tracking\n", "policies is required"),
        ("tasks:\n  - env: docking\n    policies: [pid]\n    seas: [stormy]\n",
         "unknown seas.*calm, turbulent"),
        ("tasks:\n  - env: docking\n    policies: [pid]\n    seeds: [1, 1]\n", "distinct"),
        ("tasks:\n  - env: docking\n    policies: [pid]\n    episodes: 0\n", "positive"),
        ("tasks:\n  - env: docking\n    policies: [pid]\n    options: {form: expanded}\n",
         "through the task's forms"),
        ("colour: red\ntasks: []\n", "unknown key"),
        ("tasks:\n  - env: docking\n    policies: [pid]\n    forms: [huge]\n",
         "unknown form 'huge'; valid ones are"),
        ("tasks:\n  - env: docking\n    policies: [pid]\n    forms: [0.9]\n", "must lie in"),
        ("tasks:\n  - env: tracking\n    policies: [my.mod:Ctrl]\n", "cannot import module"),
    ],
)  # fmt: skip
def test_a_malformed_yaml_suite_is_a_clear_error(tmp_path, text, message):
    with pytest.raises(ValueError, match=message):
        suites.expand(suite_file.get_suite(write(tmp_path, text)))


def test_an_unknown_suite_lists_the_valid_ones():
    with pytest.raises(ValueError, match="unknown suite 'papr'; valid ones are: paper, quick"):
        suite_file.get_suite("papr")
    with pytest.raises(ValueError, match="does not exist"):
        suite_file.get_suite("nowhere.yaml")


def test_an_unknown_policy_lists_the_valid_ones(tmp_path, monkeypatch):
    monkeypatch.setattr(registry, "available_agents", lambda: ["sac-tracking-contracted"])
    path = write(tmp_path, "tasks:\n  - env: tracking\n    policies: [nmcp]\n")
    with pytest.raises(ValueError, match="unknown policy 'nmcp'") as err:
        suites.expand(suite_file.get_suite(path))
    for name in ("nmpc", "pid", "zero", "random", "module:Class", "sac-tracking-contracted"):
        assert name in str(err.value)
    with pytest.raises(ValueError, match="does not exist"):
        registry.check_name("missing-agent.zip", "tracking")


def test_shipped_agents_are_matched_by_task_token(monkeypatch):
    mod = types.ModuleType("agents")
    mod.available = lambda: ["sac-tracking-contracted", "td3-bridge", "retracking"]
    monkeypatch.setitem(sys.modules, "agents", mod)
    assert registry.shipped_agents("tracking") == ["sac-tracking-contracted"]
    assert registry.shipped_agents("bridge") == ["td3-bridge"]
    assert registry.shipped_agents("docking") == []


def test_an_agent_is_loaded_through_agents_load_and_checked_for_its_env(monkeypatch):
    loaded = []

    class Agent:
        env_id = "TransBoat/Docking-v0"
        env_kwargs = {}

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return obs, state

    mod = types.ModuleType("agents")
    mod.available = lambda: ["sac-docking"]
    mod.load = lambda name: loaded.append(name) or Agent()
    monkeypatch.setitem(sys.modules, "agents", mod)
    pol = registry.make_policy("sac-docking", "docking", "TransBoat/Docking-v0", None, 0)
    assert isinstance(pol, Agent) and loaded == ["sac-docking"]
    with pytest.raises(ValueError, match="trained on TransBoat/Docking-v0, not on"):
        registry.make_policy("sac-docking", "tracking", "TransBoat/Tracking-v0", None, 0)


def test_a_class_without_predict_is_refused():
    import gymnasium as gym

    import transboat_gym  # noqa: F401

    env = gym.make("TransBoat/Tracking-v0")
    with pytest.raises(ValueError, match="no predict"):
        registry.make_policy(
            "tests.benchmark.policies:NoPredict", "tracking", "TransBoat/Tracking-v0", env, 0
        )
    with pytest.raises(ValueError, match="cannot import module"):
        registry.make_policy("no_such_mod:X", "tracking", "TransBoat/Tracking-v0", env, 0)
