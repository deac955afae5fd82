"""Every number the paper states beside its simulated counterpart, computed the same way.

The paper (Zhang et al., Sections IV-B and V-C) reports, with the NMPC:

* docking success over 20 repetitions: 90 / 95 % calm, 80 / 90 % turbulent (contracted /
  expanded), and the mean time to dock in turbulent water, 135 s / 95.7 s, counted from R0 to
  the successful docking (here: the mean ``time_s`` of the successful episodes);
* the reduction of the roll oscillation from the contracted to the expanded form while docking,
  24.2 % calm, 32.6 % turbulent, and of the pitch, 51.5 % / 36.1 % (here:
  ``1 - amp(expanded) / amp(contracted)`` of the docking rows' mean amplitudes);
* qualitatively, for tracking: NMPC more accurate than PID on the square and the hourglass, less
  on the circle; NMPC less total effort than PID; the expanded form more accurate than the
  contracted one, with more effort (here: ratios of the rows' mean MAE and effort, over forms or
  trajectories as the paper pools them).

Its Table I gives the boat's max speed, 0.6 / 0.4 m/s, and max steering speed, 139.80 / 60.16
deg/s (contracted / expanded); :mod:`.table_i` measures them through the env for each fidelity
(open loop, calm water, no episode of the suite), and :func:`compare` puts them beside the
paper's when it is given them.

Rows the suite does not hold give ``sim: null`` and a note.
"""

from __future__ import annotations

from typing import Any

from .suites import Suite

__all__ = ["PAPER_POLICY", "PAPER_SOURCE", "compare"]

PAPER_POLICY = "nmpc"
PAPER_SOURCE = (
    "Zhang et al., 'Design and Control of the TransBoat', Sec. IV-B (tracking) and V-C (docking)"
)
_FORMS = ("contracted", "expanded")
_SUCCESS = {("calm", "contracted"): 90.0, ("calm", "expanded"): 95.0,
            ("turbulent", "contracted"): 80.0, ("turbulent", "expanded"): 90.0}  # fmt: skip
_TIME_TURBULENT = {"contracted": 135.0, "expanded": 95.7}
_REDUCTION = {("roll", "calm"): 24.2, ("roll", "turbulent"): 32.6,
              ("pitch", "calm"): 51.5, ("pitch", "turbulent"): 36.1}  # fmt: skip
# trajectory -> the controller the paper found more accurate
_TRACKING_WINNER = {"circle": "pid", "square": "nmpc", "hourglass": "nmpc"}
_MISSING = "not in this suite"
#: Table I: form -> (max speed [m/s], max steering speed [deg/s])
_TABLE_I = {"contracted": (0.6, 139.80), "expanded": (0.4, 60.16)}


class _Index:
    """Mean of a metric by (task kind, trajectory, policy, form, sea) over the suite's rows."""

    def __init__(self, suite: Suite, rows: list[dict[str, Any]]) -> None:
        kinds = {t.name: (t.kind, dict(t.options).get("trajectory")) for t in suite.tasks}
        self.means: dict[tuple, float] = {}
        for row in rows:
            kind, traj = kinds[row["task"]]
            for name, agg in row["metrics"].items():
                key = (kind, traj, row["policy"], row["form"], row["sea"], name)
                if agg["mean"] is not None and key not in self.means:  # first task wins
                    self.means[key] = agg["mean"]

    def get(self, kind, traj, policy, form, sea, name) -> float | None:
        return self.means.get((kind, traj, policy, form, sea, name))


def _num(quantity: str, unit: str, paper: float, sim: float | None, note: str = "") -> dict:
    entry: dict[str, Any] = {
        "quantity": quantity,
        "unit": unit,
        "paper": paper,
        "sim": None if sim is None else round(sim, 4),
        "difference": None if sim is None else round(sim - paper, 4),
    }
    if note or sim is None:
        entry["note"] = _MISSING if sim is None else note
    return entry


def _verdict(quantity: str, paper: str, sim: str | None, agrees: bool | None, note: str) -> dict:
    entry: dict[str, Any] = {
        "quantity": quantity,
        "unit": "-",
        "paper": paper,
        "sim": sim,
        "difference": None if agrees is None else ("agrees" if agrees else "differs"),
    }
    entry["note"] = note if sim is not None else _MISSING
    return entry


def _ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b == 0:
        return None
    return a / b


def _mean(values: list[float | None]) -> float | None:
    """Mean of the values the suite has (``None``: it has none)."""
    have = [v for v in values if v is not None]
    return sum(have) / len(have) if have else None


def _settled(steady: bool, time_s: float) -> str:
    if steady:
        return f"steady after {time_s:.3g} s"
    return f"not steady after {time_s:.3g} s (the last value)"


def _table_i_entries(measured: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Table I's rows of the comparison, from :func:`.table_i.table_i`'s measurements (those of
    a form Table I has), in their order: max speed, then max steering speed, per measurement."""
    entries = []
    for m in measured:
        if m["form"] not in _TABLE_I:
            continue
        speed, steering = _TABLE_I[m["form"]]
        where = f"{m['form']}, fidelity {m['fidelity']}"
        d90 = m["distance_to_90_m"]
        reach = "" if d90 is None else f"; 90 % after {d90:.3g} m, {m['time_to_90_s']:.3g} s"
        entries.append(
            _num(
                f"Table I max speed, {where}",
                "m/s",
                speed,
                m["max_speed_mps"],
                "full forward thrust from rest, straight, calm water: "
                + _settled(m["speed_steady"], m["speed_time_s"])
                + reach,
            )
        )
        entries.append(
            _num(
                f"Table I max steering speed, {where}",
                "deg/s",
                steering,
                m["max_yaw_rate_deg_s"],
                "largest pure yaw moment from rest, calm water: |r| "
                + _settled(m["yaw_steady"], m["yaw_time_s"]),
            )
        )
    return entries


def compare(
    suite: Suite, rows: list[dict[str, Any]], table_i: list[dict[str, Any]] | None = None
) -> dict[str, Any]:
    """The ``paper`` object of ``summary.json``; with ``table_i`` (the measurements of
    :func:`.table_i.table_i`) its entries end with Table I's rows."""
    ix = _Index(suite, rows)
    p = PAPER_POLICY
    entries = []
    for (sea, form), value in _SUCCESS.items():
        sim = ix.get("docking", None, p, form, sea, "success_rate")
        entries.append(
            _num(f"docking success, {sea}, {form}", "%", value, None if sim is None else 100 * sim)
        )
    for form, value in _TIME_TURBULENT.items():
        sim = ix.get("docking", None, p, form, "turbulent", "time_s")
        entries.append(
            _num(f"docking time, turbulent, {form}", "s", value, sim, "mean over docked episodes")
        )
    for (angle, sea), value in _REDUCTION.items():
        amp = [ix.get("docking", None, p, f, sea, f"{angle}_amp_deg") for f in _FORMS]
        r = _ratio(amp[1], amp[0])
        entries.append(
            _num(
                f"{angle} oscillation reduction contracted -> expanded, docking, {sea}",
                "%",
                value,
                None if r is None else 100 * (1 - r),
                "1 - amp(expanded) / amp(contracted), amp = sqrt(2) std of the angle",
            )
        )
    for traj, winner in _TRACKING_WINNER.items():
        mae = {
            c: _mean([ix.get("tracking", traj, c, f, "calm", "mae_m") for f in _FORMS])
            for c in ("nmpc", "pid")
        }
        r = _ratio(mae["nmpc"], mae["pid"])
        sim_winner = None if r is None else ("nmpc" if r < 1 else "pid")
        entries.append(
            _verdict(
                f"tracking {traj}: the more accurate controller",
                f"{winner.upper()} better",
                None if r is None else f"{sim_winner.upper()} better (MAE NMPC/PID = {r:.3g})",
                None if r is None else sim_winner == winner,
                "mean MAE over both forms, calm water",
            )
        )
    effort = {
        c: _mean(
            [
                ix.get("tracking", t, c, f, "calm", "effort")
                for t in _TRACKING_WINNER
                for f in _FORMS
            ]
        )
        for c in ("nmpc", "pid")
    }
    r = _ratio(effort["nmpc"], effort["pid"])
    entries.append(
        _verdict(
            "tracking: total control effort, NMPC vs PID",
            "NMPC less",
            None if r is None else f"NMPC {'less' if r < 1 else 'more'} (NMPC/PID = {r:.3g})",
            None if r is None else r < 1,
            "mean int f^T f dt over the suite's trajectories and forms",
        )
    )
    for c in ("nmpc", "pid"):
        for metric, paper_says, better in (
            ("mae_m", "expanded more accurate", lambda x: x < 1),
            ("effort", "expanded more effort", lambda x: x > 1),
        ):
            vals = {
                f: _mean([ix.get("tracking", t, c, f, "calm", metric) for t in _TRACKING_WINNER])
                for f in _FORMS
            }
            r = _ratio(vals["expanded"], vals["contracted"])
            word = "MAE" if metric == "mae_m" else "effort"
            entries.append(
                _verdict(
                    f"tracking with {c.upper()}: {word}, expanded vs contracted",
                    paper_says,
                    None if r is None else f"expanded/contracted {word} = {r:.3g}",
                    None if r is None else better(r),
                    "mean over the suite's trajectories, calm water",
                )
            )
    if table_i is not None:
        entries += _table_i_entries(table_i)
    return {"source": PAPER_SOURCE, "policy": p, "entries": entries}
