"""``transboat-sysid`` end to end on synthetic logs, and the parameter-file contract."""

from __future__ import annotations

import json

import numpy as np
import pytest

from transboat_gym.dynamics.drag import QuadraticDrag
from transboat_gym.dynamics.params import HYDRO_NAMES, PAPER_PARAMS, load_params
from transboat_gym.sysid import generate_set, write_log
from transboat_gym.sysid.cli import main
from transboat_gym.sysid.results import load_drag

from .test_fit import DRAG, TRUTH


def _write_set(folder, drag=None):
    folder.mkdir()
    logs = generate_set(TRUTH, [0.0, 0.25, 0.5], rate_hz=30.0, duration_s=6.0, drag=drag)
    suffix = {"straight": ".csv", "circle": ".parquet", "spin": ".jsonl"}
    for l, takes in logs.items():
        for kind, log in takes.items():
            write_log(log, folder / f"{kind}_{l}{suffix[kind]}")
    return folder


def test_cli_writes_a_loadable_parameter_file_and_plots(tmp_path, capsys):
    logs = _write_set(tmp_path / "logs")
    out, plots = tmp_path / "boat.json", tmp_path / "plots"
    assert main([str(logs), "--out", str(out), "--plots", str(plots)]) == 0
    doc = json.loads(out.read_text())
    for n in HYDRO_NAMES:
        assert len(doc[n]) == 3  # [c2, c1, c0]
    params = load_params(str(out))
    grid = np.linspace(0, 0.5, 11)
    np.testing.assert_allclose(params.hydro(grid), TRUTH.hydro(grid), rtol=1e-3)
    assert load_drag(doc) is None and doc["_model"] == "paper"
    assert set(doc["_residuals"]) == {"0", "0.25", "0.5"}
    assert sorted(p.name for p in plots.iterdir()) == [
        "sysid_parameters.png",
        "sysid_residuals.png",
    ]
    text = capsys.readouterr().out
    assert "Residuals per run" in text and "Table II" in text
    assert str(logs / "spin_0.25.jsonl") in doc["_residuals"]["0.25"]
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_cli_rich_model_order_and_validation(tmp_path):
    logs = _write_set(tmp_path / "logs", drag=DRAG)
    out = tmp_path / "rich.json"
    held = tmp_path / "held.csv"
    write_log(
        generate_set(TRUTH, [0.1], rate_hz=30.0, duration_s=4.0, drag=DRAG)[0.1]["circle"], held
    )
    rc = main([str(logs), "--out", str(out), "--model", "rich", "--order", "1",
               "--validate", str(held)])  # fmt: skip
    assert rc == 0
    doc = json.loads(out.read_text())
    assert all(len(doc[n]) == 2 for n in HYDRO_NAMES)
    drag = load_drag(doc)
    assert isinstance(drag, QuadraticDrag) and doc["_thrust_time_constant_s"] == 0.15
    assert doc["_validation"]["rms_speed"] < 0.05


def test_table_ii_file_is_the_paper_model(tmp_path):
    path = tmp_path / "table2.json"
    PAPER_PARAMS.to_json(path)
    loaded = load_params(str(path))
    for n in HYDRO_NAMES:
        np.testing.assert_array_equal(getattr(loaded, n), getattr(PAPER_PARAMS, n))


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["missing.csv"], "missing.csv: no such file"),
        (["{bad}"], r"bad\.csv: time is not increasing at row 3"),
    ],
)
def test_cli_bad_input_exits_2_naming_the_problem(tmp_path, capsys, argv, match):
    bad = tmp_path / "bad.csv"
    logs = generate_set(TRUTH, [0.0], rate_hz=30.0, duration_s=2.0)[0.0]["straight"]
    write_log(logs, bad)
    lines = bad.read_text().splitlines()
    lines[4] = lines[2]
    bad.write_text("\n".join(lines) + "\n")
    argv = [a.replace("{bad}", str(bad)) for a in argv]
    out = tmp_path / "p.json"
    assert main([*argv, "--out", str(out)]) == 2
    assert pytest.importorskip("re").search(match, capsys.readouterr().err)
    assert not out.exists()
