"""The fleet task of transboat-bench: a small YAML fleet suite end to end, the onset counter,
the rows' keys, the scaling and target, and bad input caught before any episode runs."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from transboat_bench import cli, fleet, schema, store, suite_file, suites, summary

pytest.importorskip("pettingzoo")
pytest.importorskip("scipy")

SMALL = """
name: small-fleet
tasks:
  - name: fleet-small
    env: fleet
    options: {n_blocks: 2}
    boats: [1, 2]
    layouts: [bridge]
    policies: [fleet-pid]
    seeds: [0, 1]
    max_episode_steps: 1500  # 150 s: the planner builds 2 blocks in ~70-85 s
"""


def load(path):
    return json.loads(Path(path).read_text())


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fleet")
    suite = tmp / "small.yaml"
    suite.write_text(SMALL)
    out = tmp / "out"
    assert cli.main(["--suite", str(suite), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    return suite, out


def test_a_small_fleet_suite_runs_end_to_end_and_validates(small):
    _, out = small
    result = load(out / "summary.json")
    schema.validate_summary(result)
    assert result["suite"] == "small-fleet" and result["format"] == summary.FORMAT
    records = [json.loads(x) for x in (out / store.EPISODES).read_text().splitlines()]
    assert len(records) == 4 and {(r["boats"], r["layout"]) for r in records} == {
        (1, "bridge"),
        (2, "bridge"),
    }
    rows = {(r["task"], r["policy"], r["form"], r["sea"], r["boats"], r["layout"]): r
            for r in result["rows"]}  # fmt: skip
    assert set(rows) == {("fleet-small", "fleet-pid", "contracted", "calm", k, "bridge")
                         for k in (1, 2)}  # fmt: skip
    for row in rows.values():
        m = row["metrics"]
        assert set(m) == {"build_time_s", "success_rate", "blocks_placed", "collisions",
                          "energy_j"}  # fmt: skip
        assert row["episodes"] == 2
        # the suite reports what the planner achieves: the counts agree, whatever it is
        built = round(2 * m["success_rate"]["mean"])
        assert m["build_time_s"]["n"] == built and 0 <= m["blocks_placed"]["mean"] <= 2
        if built:
            assert 0 < m["build_time_s"]["mean"] <= 150 and m["blocks_placed"]["mean"] > 0
        assert m["energy_j"]["mean"] > 0 and m["collisions"]["mean"] >= 0
    for r in records:
        assert (r["metrics"]["build_time_s"] is None) == (r["metrics"]["success_rate"] == 0)
        assert r["steps"] <= 1500 and len(r["trace"]["t"]) == len(r["trace"]["blocks_placed"])
    scaling = {e["boats"]: e for e in result["fleet"]["scaling"]}
    t1 = rows[("fleet-small", "fleet-pid", "contracted", "calm", 1, "bridge")]
    t2 = rows[("fleet-small", "fleet-pid", "contracted", "calm", 2, "bridge")]
    b1, b2 = (r["metrics"]["build_time_s"]["mean"] for r in (t1, t2))
    if b1 is not None and b2 is not None:
        assert scaling[1]["time_ratio"] == 1.0
        assert scaling[2]["time_ratio"] == pytest.approx(b2 / b1)
        assert scaling[2]["speedup"] == pytest.approx(b1 / b2)
    else:
        assert scaling[2]["time_ratio"] is None and scaling[2]["speedup"] is None
    assert scaling[2]["collisions"] == round(2 * t2["metrics"]["collisions"]["mean"])
    assert result["fleet"]["targets"] == []  # no 4-boat row: the target is not evaluated
    assert (out / "fleet_scaling.png").read_bytes()[:4] == b"\x89PNG"
    report = (out / "report.md").read_text()
    assert "## Fleet: build time against one boat" in report and "fleet_scaling.png" in report
    assert "not evaluated" in report
    assert "Against the paper" not in report  # nothing of the paper's in a fleet suite
    assert "table_i" not in result  # nor the boat's Table I figures


def test_fleet_episodes_are_deterministic_and_resume(small, tmp_path):
    suite, out = small
    again = tmp_path / "again"
    assert cli.main(["--suite", str(suite), "--out", str(again), "--workers", "1", "--quiet",
                     "--no-plots"]) == 0  # fmt: skip
    assert load(again / "summary.json") == load(out / "summary.json")
    a = sorted((out / store.EPISODES).read_text().splitlines())
    b = sorted((again / store.EPISODES).read_text().splitlines())
    strip = [{k: v for k, v in json.loads(x).items() if k != "wall_s"} for x in a]
    assert strip == [{k: v for k, v in json.loads(x).items() if k != "wall_s"} for x in b]
    # every episode is done: a resume runs none and writes the same summary
    assert cli.main(["--suite", str(suite), "--out", str(again), "--resume", "--quiet",
                     "--no-plots"]) == 0  # fmt: skip
    assert load(again / "summary.json") == load(out / "summary.json")
    # half of them lost (as after a kill): a resume runs those and gives the same summary
    lines = (again / store.EPISODES).read_text().splitlines()
    (again / store.EPISODES).write_text("".join(x + "\n" for x in lines[:2]))
    assert cli.main(["--suite", str(suite), "--out", str(again), "--resume", "--quiet",
                     "--no-plots", "--workers", "1"]) == 0  # fmt: skip
    assert load(again / "summary.json") == load(out / "summary.json")
    assert len((again / store.EPISODES).read_text().splitlines()) == 4


def test_contact_onsets_count_each_boat_going_into_contact():
    seq = [
        [0, 0, 0],
        [1, 1, 0],  # boats 0 and 1 collide: 2 onsets
        [1, 1, 0],  # held: nothing new
        [0, 1, 1],  # boat 2 touches boat 1 (still in contact): 1 onset
        [0, 0, 0],
        [1, 0, 1],  # 0 and 2 collide: 2 onsets
    ]
    assert fleet.contact_onsets(seq) == 5
    assert fleet.contact_onsets([[1, 1]]) == 2  # in contact from the first step: an onset
    assert fleet.contact_onsets([[0, 0]] * 5) == 0
    assert fleet.contact_onsets([]) == 0
    assert fleet.contact_onsets([0, 1, 1, 0, 1]) == 2  # one boat, (T,)


def test_the_builtin_fleet_suite_and_its_row_keys():
    suite = suite_file.get_suite("fleet")
    specs = suites.expand(suite)
    assert len(specs) == 3 * 2 * 20
    assert {(s.boats, s.layout) for s in specs} == {
        (k, lay) for k in (1, 2, 4) for lay in ("bridge", "platform")
    }
    assert all(dict(s.options)["n_blocks"] == 6 and s.policy == "fleet-pid" for s in specs)
    assert len({s.id for s in specs}) == len(specs)
    assert len({s.row_key for s in specs}) == 6
    spec = specs[0]
    assert json.loads(spec.id)[-2:] == [spec.boats, spec.layout]
    assert spec.row_key[-2:] == (spec.boats, spec.layout)
    # the other kinds keep their ids, row keys and configuration hashes
    other = suites.expand(suite_file.get_suite("quick"))[0]
    assert len(json.loads(other.id)) == 6 and len(other.row_key) == 4
    assert all("boats" not in t.as_dict() for t in suite_file.get_suite("quick").tasks)
    from transboat_gym.multiagent.core import MAX_BOATS

    assert fleet.MAX_BOATS == MAX_BOATS
    # neither the paper nor the quick suite runs a fleet
    for name in ("paper", "quick"):
        assert all(t.kind != "fleet" for t in suite_file.get_suite(name).tasks)


def _row(boats, build, coll=0.0, success=1.0, layout="bridge", n=20):
    stat = lambda v: {"mean": v, "iqm": v, "ci95": [v, v], "n": n if v is not None else 0}  # noqa: E731
    return {
        "task": "fleet", "policy": "fleet-pid", "form": "contracted", "sea": "calm",
        "boats": boats, "layout": layout, "episodes": n,
        "metrics": {"build_time_s": stat(build), "success_rate": stat(success),
                    "blocks_placed": stat(6.0), "collisions": stat(coll),
                    "energy_j": stat(100.0 * boats)},
    }  # fmt: skip


def test_the_target_is_reported_met_or_not_with_the_numbers():
    suite = suite_file.get_suite("fleet")
    met = fleet.scaling(suite, [_row(1, 250.0), _row(2, 150.0), _row(4, 90.0)])
    (target,) = met["targets"]
    assert target["met"] and target["time_ratio"] == pytest.approx(0.36)
    assert target["text"].startswith("met: 4 boats 90.0 s vs 1 boat 250.0 s (ratio 0.36)")
    by = {e["boats"]: e for e in met["scaling"]}
    assert by[2]["speedup"] == pytest.approx(250 / 150) and by[4]["collisions"] == 0
    slow = fleet.scaling(suite, [_row(1, 250.0), _row(4, 120.0, coll=0.1)])["targets"][0]
    assert not slow["met"] and "ratio 0.48 > 0.4" in slow["text"] and slow["collisions"] == 2
    unfinished = fleet.scaling(suite, [_row(1, 250.0), _row(4, None, success=0.0)])
    t = unfinished["targets"][0]
    assert not t["met"] and t["time_ratio"] is None and "finished 0/20" in t["text"]
    platform_only = fleet.scaling(suite, [_row(1, 250.0, layout="platform"),
                                          _row(4, 80.0, layout="platform")])  # fmt: skip
    assert platform_only["targets"] == []
    assert fleet.scaling(suite, []) is None
    doc = {"format": summary.FORMAT, "suite": "fleet", "config": "x", "rows": [_row(1, 250.0)],
           "paper": {"source": "s", "policy": "nmpc", "entries": []}, "fleet": met}  # fmt: skip
    schema.validate_summary(doc)
    bad = copy.deepcopy(doc)
    bad["rows"][0]["layout"] = "tower"
    with pytest.raises(ValueError, match="is not one of"):
        schema.validate_summary(bad)
    bad = copy.deepcopy(doc)
    bad["fleet"]["targets"][0]["met"] = "yes"
    with pytest.raises(ValueError, match="expected boolean"):
        schema.validate_summary(bad)


TASK = "tasks:\n  - env: fleet\n    options: {{n_blocks: 2}}\n    policies: [{policy}]\n{extra}"


@pytest.mark.parametrize(
    ("policy", "extra", "message"),
    [
        ("fleet-pid", "    layouts: [tower]\n", "unknown layouts \\['tower'\\]; valid ones are: "
         "bridge, platform"),
        ("fleet-pid", "    boats: [0, 2]\n", "boats \\[0\\] out of range; a fleet has 1..8"),
        ("fleet-pid", "    boats: [9]\n", "boats \\[9\\] out of range"),
        ("fleet-pid", "    boats: [2, 2]\n", "lists a fleet size twice"),
        ("fleet-lqr", "", "unknown fleet policy 'fleet-lqr'; valid ones are: fleet-pid, "
         "fleet-nmpc, zero, random"),
        ("nmpc", "", "unknown fleet policy 'nmpc'"),
        ("fleet-pid", "    seas: [turbulent]\n", "calm water only"),
        ("fleet-pid", "    options: {layout: bridge}\n", "through the task's boats/layouts"),
        ("fleet-pid", "    forms: [expanded]\n    boats: [4]\n    options: {n_blocks: 6}\n",
         "4 boats, bridge\\): n_boats=4 does not fit"),
        ("fleet-pid", "    options: {n_blocks: 2, speed: 3}\n", "unknown construction_v0 option"),
    ],
)  # fmt: skip
def test_bad_fleet_input_is_a_clear_error_before_any_episode(tmp_path, capsys, policy, extra,
                                                             message):  # fmt: skip
    text = TASK.format(policy=policy, extra=extra)
    if "options:" in extra:  # the task's own options replace the default line
        text = text.replace("    options: {n_blocks: 2}\n", "", 1)
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    assert cli.main(["--suite", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "transboat-bench: error:" in err
    import re

    assert re.search(message, err), err
    assert not out.exists()


def test_fleet_keys_and_policies_stay_with_the_fleet(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("tasks:\n  - env: bridge\n    policies: [nmpc]\n    boats: [2]\n")
    assert cli.main(["--suite", str(path)]) == 2
    assert "['boats'] only apply to env fleet" in capsys.readouterr().err
    assert cli.main(["--suite", "quick", "--policy", "fleet-pid"]) == 2
    assert "'fleet-pid' drives a fleet (env: fleet) only" in capsys.readouterr().err
    assert cli.main(["--suite", "fleet", "--policy", "pid"]) == 2
    assert "unknown fleet policy 'pid'" in capsys.readouterr().err
