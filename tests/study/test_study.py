"""Design studies (optune.study): schema, grids, runs, resumability, parallel and Dask.

The runs use a cheap problem (PI, IAE setpoint step, M_s <= 1.6, Padé(2), no exact
polish) so that a 4-point study takes a few seconds.
"""

from __future__ import annotations

import csv
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from optune.cli import study_main
from optune.errors import ConfigError
from optune.io.config import load_config, parse_config
from optune.model.plants import FOPTD, IPTD, SOPTD
from optune.study import (
    STUDY_KEYS,
    ProgressBar,
    StudyInterrupted,
    StudyProgress,
    gains_figure,
    pareto_ms_figure,
    parse_study,
    plan_points,
    read_study_csv,
    run_study,
)
from optune.study.plot import robustness_figure, zip_runs

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
SHIPPED = ("study_theta_ratio", "study_pareto_ms", "study_overshoot", "study_robustness")


def fast_raw(study: dict | None = None, **over) -> dict:
    raw = {
        "name": "fast",
        "plant": {"gain": 1.0, "time_constant": 1.0, "delay": 0.3},
        "controller": {"type": "pi"},
        "objective": {"criterion": "iae", "scenario": "setpoint", "horizon": None},
        "constraints": {"max_sensitivity": 1.6},
        "model": {"pade_order": 2},
        "baselines": ["simc-tight", "amigo"],
        "study": {"sweep": [{"field": "plant.delay_ratio",
                             "logspace": {"start": 0.1, "stop": 2.0, "num": 4}}],
                  "polish": False, "workers": 1},
    }
    if study is not None:
        raw["study"] = study
    raw.update(over)
    return raw


def fast_cfg(study: dict | None = None, **over):
    return parse_config(fast_raw(study, **over))


def csv_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


class Counter:
    """A progress callback counting the points computed by a run."""

    def __init__(self) -> None:
        self.events: list[StudyProgress] = []

    def __call__(self, ev: StudyProgress) -> None:
        self.events.append(ev)

    @property
    def rows(self) -> list:
        return [e.row for e in self.events if e.row is not None]


@pytest.fixture(scope="module")
def base_run(tmp_path_factory):
    """The 4-point θ/τ study, in-process (workers = 1)."""
    out = tmp_path_factory.mktemp("base") / "out"
    cnt = Counter()
    res = run_study(fast_cfg(), out, progress=cnt)
    return res, cnt


# ============================================================================ schema
def _sweep(**axis):
    return {"sweep": [{"field": "plant.delay_ratio", **axis}]}


BAD = [
    ({"sweep": [{"field": "plant.delai", "values": [1]}]},
     "study.sweep[0].field: must be one of plant.gain, "),
    ({"sweep": [{"values": [1]}]}, "study.sweep[0].field: required"),
    (_sweep(values=[]), "study.sweep[0].values: must be a non-empty list, got list"),
    (_sweep(values=3), "study.sweep[0].values: must be a non-empty list, got 3"),
    (_sweep(values=[1, [2]]), "study.sweep[0].values[1]: must be a number, string, boolean or "
                              "null, got list"),
    (_sweep(values=[0.5, 0.5]), "study.sweep[0].values[1]: must not repeat a value"),
    (_sweep(linspace={"start": 0, "stop": 1}), "study.sweep[0].linspace.num: required"),
    (_sweep(linspace={"start": 0, "stop": 1, "num": 0}),
     "study.sweep[0].linspace.num: must be an integer >= 1, got 0"),
    (_sweep(linspace={"start": 0, "stop": 1, "num": 2.5}),
     "study.sweep[0].linspace.num: must be an integer >= 1, got 2.5"),
    (_sweep(linspace={"start": "a", "stop": 1, "num": 2}),
     "study.sweep[0].linspace.start: must be a finite number, got 'a'"),
    (_sweep(linspace={"start": 10**400, "stop": 1, "num": 2}),   # beyond the float range
     "study.sweep[0].linspace.start: must be a finite number, got 1000"),
    (_sweep(linspace={"start": 0, "stop": 1, "n": 2}),
     "study.sweep[0].linspace: unknown key 'n'; valid keys are: start, stop, num"),
    (_sweep(logspace={"start": 0, "stop": 1, "num": 3}),
     "study.sweep[0].logspace.start: must be > 0, got 0"),
    (_sweep(linspace=[0, 1]), "study.sweep[0].linspace: must be a mapping {start, stop, num}"),
    (_sweep(values=[1], linspace={"start": 0, "stop": 1, "num": 2}),
     "study.sweep[0]: needs exactly one of values, linspace, logspace, got values and linspace"),
    (_sweep(), "study.sweep[0]: needs exactly one of values, linspace, logspace, got none"),
    ({"sweep": [{"field": "plant.delay", "valeus": [1]}]},
     "study.sweep[0]: unknown key 'valeus'; valid keys are: field, values, linspace, logspace"),
    ({"sweeps": []}, "study: unknown key 'sweeps'; valid keys are: " + ", ".join(STUDY_KEYS)),
    ({"sweep": []}, "study.sweep: must be a non-empty list of axes"),
    ({"sweep": "plant.delay"}, "study.sweep: must be a non-empty list of axes"),
    ({**_sweep(values=[1]), "executor": "dask"},
     "study.scheduler: required with executor: dask"),
    ({**_sweep(values=[1]), "executor": "threads"},
     "study.executor: must be one of processes, dask, got 'threads'"),
    ({**_sweep(values=[1]), "mode": "outer"}, "study.mode: must be one of product, zip"),
    ({**_sweep(values=[1]), "workers": 0}, "study.workers: must be an integer >= 1 or null"),
    ({**_sweep(values=[1]), "baselines": "yes"}, "study.baselines: must be true or false"),
    ({"sweep": [{"field": "plant.delay", "values": [1, 2]},
                {"field": "plant.delay", "values": [3]}]},
     "study.sweep[1].field: must not repeat a field"),
    ({"sweep": [{"field": "plant.delay", "values": [1, 2]},
                {"field": "plant.delay_ratio", "values": [3]}]},
     "study.sweep[1].field: plant.delay_ratio sets plant.delay"),
    ({"sweep": [{"field": "plant.delay", "values": [1, 2, 3]},
                {"field": "constraints.max_sensitivity", "values": [1.5, 2]}], "mode": "zip"},
     "study.sweep[1]: mode zip needs every axis to have 3 values (as study.sweep[0]), got 2"),
]


@pytest.mark.parametrize("study,message", BAD, ids=[m.split(":")[0] + f"#{i}"
                                                   for i, (_, m) in enumerate(BAD)])
def test_schema_errors_are_one_line_naming_the_path(study, message):
    with pytest.raises(ConfigError) as exc:
        plan_points(fast_cfg(study))
    text = str(exc.value)
    assert text.startswith(message), text
    assert "\n" not in text


@pytest.mark.parametrize("study,message", [
    ({"sweep": [{"field": "constraints.max_sensitivity", "values": [1.5, 0.9]}]},
     "study.sweep[0].values[1]: constraints.max_sensitivity: must be > 1 or null, got 0.9"),
    ({"sweep": [{"field": "plant.delay_ratio", "linspace": {"start": -1, "stop": 1, "num": 3}}]},
     "study.sweep[0].linspace (value -1): plant.delay_ratio: must be a finite number >= 0"),
    ({"sweep": [{"field": "controller.type", "values": ["pi", "pidd"]}]},
     "study.sweep[0].values[1]: controller.type: must be one of p, pi, pd, pid, got 'pidd'"),
    ({"sweep": [{"field": "model.pade_order", "linspace": {"start": 1, "stop": 3, "num": 3}}]},
     "study.sweep[0].linspace (value 1): model.pade_order: must be an integer 1..12"),
    ({"sweep": [{"field": "objective.weights.setpoint", "values": [0.2, 0.8]}]},
     "study.sweep: points objective.weights.setpoint=0.2 and objective.weights.setpoint=0.8 "
     "give the same configuration"),
])
def test_point_values_are_validated_by_the_config_schema(study, message):
    with pytest.raises(ConfigError) as exc:
        plan_points(fast_cfg(study))
    assert str(exc.value).startswith(message), str(exc.value)
    assert "\n" not in str(exc.value)


def test_missing_study_block_is_an_error():
    with pytest.raises(ConfigError, match=r"^study: required section is missing"):
        parse_study(None)


def test_study_main_bad_input_exits_2_with_one_line(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    raw = fast_raw({"sweep": [{"field": "plant.delai", "values": [1]}]})
    path.write_text(yaml.safe_dump(raw))
    assert study_main(str(path), str(tmp_path / "out"), [], True) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("optune: error: study.sweep[0].field: must be one of ")
    assert f"(in {path})" in err
    # overrides reach the study block; a missing file is bad input too
    assert study_main(str(path), str(tmp_path / "out"),
                      ['study.sweep=[{field: plant.delay, values: [0.1]}]',
                       "study.executor=dask"], True) == 2
    assert "study.scheduler: required with executor: dask" in capsys.readouterr().err
    assert study_main(str(tmp_path / "nope.yaml"), None, [], True) == 2


# ============================================================================ grids
def test_linspace_and_logspace_match_numpy():
    s = parse_study({"sweep": [
        {"field": "plant.delay_ratio", "logspace": {"start": 0.05, "stop": 10, "num": 40}},
        {"field": "constraints.max_sensitivity", "linspace": {"start": 1.2, "stop": 2.0,
                                                              "num": 9}}]})
    lg, ln = s.axes
    np.testing.assert_allclose(lg.values, np.logspace(np.log10(0.05), 1.0, 40), rtol=1e-12)
    assert lg.values[0] == 0.05 and lg.values[-1] == 10.0  # the values, not exponents
    np.testing.assert_array_equal(ln.values, np.linspace(1.2, 2.0, 9))
    assert lg.log and not ln.log
    assert s.size == 360
    one = parse_study(_sweep(linspace={"start": 0.3, "stop": 0.3, "num": 1}))
    assert one.axes[0].values == (0.3,)


def test_product_is_a_snake_walk_and_zip_pairs():
    cfg = fast_cfg({"sweep": [{"field": "plant.delay", "values": [0.1, 0.2, 0.3]},
                              {"field": "constraints.max_sensitivity", "values": [1.4, 1.6]}]})
    pts = plan_points(cfg)
    got = [(p.value("plant.delay"), p.value("constraints.max_sensitivity")) for p in pts]
    assert got == [(0.1, 1.4), (0.1, 1.6), (0.2, 1.6), (0.2, 1.4), (0.3, 1.4), (0.3, 1.6)]
    assert sorted(got) == sorted((a, b) for a in (0.1, 0.2, 0.3) for b in (1.4, 1.6))
    # neighbours differ in one axis by one step
    for a, b in zip(got, got[1:], strict=False):
        assert (a[0] == b[0]) != (a[1] == b[1])
    assert [p.index for p in pts] == list(range(6))
    assert len({p.id for p in pts}) == 6
    z = plan_points(fast_cfg({"mode": "zip", "sweep": [
        {"field": "plant.delay", "values": [0.1, 0.2, 0.3]},
        {"field": "constraints.max_sensitivity", "values": [1.4, 1.5, 1.6]}]}))
    assert [(p.value("plant.delay"), p.value("constraints.max_sensitivity")) for p in z] == \
        [(0.1, 1.4), (0.2, 1.5), (0.3, 1.6)]


def test_delay_ratio_sets_delay_from_the_time_constant():
    cfg = fast_cfg({"sweep": [{"field": "plant.delay_ratio", "values": [0.5, 2]},
                              {"field": "plant.time_constant", "values": [2.0]}]})
    pts = plan_points(cfg)
    for p in pts:
        pc = parse_config(p.raw)
        assert pc.plant.tau == 2.0
        assert pc.plant.theta == pytest.approx(p.value("plant.delay_ratio") * 2.0)


def test_point_ids_are_stable_and_depend_on_the_configuration():
    a = [p.id for p in plan_points(fast_cfg())]
    assert a == [p.id for p in plan_points(fast_cfg())]
    # execution options do not change ids (a study can resume with other workers)
    st = fast_raw()["study"] | {"workers": 2, "chunk_size": 1}
    assert a == [p.id for p in plan_points(fast_cfg(st))]
    # anything that changes a result does
    b = [p.id for p in plan_points(fast_cfg(objective={"criterion": "itae"}))]
    assert not set(a) & set(b)
    c = [p.id for p in plan_points(fast_cfg(fast_raw()["study"] | {"polish": True}))]
    assert not set(a) & set(c)
    # the display units (units.time, plant.units) change no number: not the ids either,
    # so a study.csv written before they existed still resumes
    raw = fast_raw()
    raw["units"] = {"time": "min"}
    raw["plant"] = dict(raw["plant"]) | {"units": {"output_span": 2, "input_span": 1}}
    assert a == [p.id for p in plan_points(parse_config(raw))]


# ============================================================================ runs
def test_small_study_writes_one_valid_row_per_point(base_run):
    res, cnt = base_run
    assert res.total == 4 and res.done == 4 and res.computed == 4 and res.resumed == 0
    assert res.exit_code == 0
    rows = csv_rows(res.csv_path)
    assert len(rows) == 4
    assert [int(r["index"]) for r in rows] == [0, 1, 2, 3]
    assert len({r["point_id"] for r in rows}) == 4
    for r in rows:
        assert r["status"] == "verified"
        assert float(r["kp"]) > 0 and float(r["ki"]) > 0
        assert float(r["ms"]) <= 1.6 * (1 + 1e-3)
        assert float(r["objective_exact"]) > 0 and float(r["objective_model"]) > 0
        assert math.isclose(float(r["delay"]), float(r["plant.delay_ratio"]), rel_tol=1e-12)
        for b in ("simc-tight", "amigo"):
            assert float(r[f"{b}.ratio"]) == pytest.approx(
                float(r[f"{b}.objective"]) / float(r["objective_exact"]))
    # every point but the first was warm-started from its neighbour
    assert [r["warm_started"] for r in rows] == ["false", "true", "true", "true"]
    assert res.tune_calls == sum(int(r["tune_calls"]) for r in rows)
    # progress: a start event and one per point, ending at 4/4
    assert [e.done for e in cnt.events] == [0, 1, 2, 3, 4]
    assert cnt.events[-1].rate > 0
    names = {p.name for p in res.figures}
    assert names == {"gains_vs_delay_ratio.png", "baseline_ratio.png"}
    for p in res.figures:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = res.md_path.read_text()
    assert "4/4 done" in md and "simc-tight" in md and "![baseline_ratio]" in md


def test_resume_skips_finished_points_and_drops_a_partial_line(base_run, tmp_path):
    res, _ = base_run
    out = tmp_path / "out"
    shutil.copytree(res.out_dir, out)
    lines = (out / "study.csv").read_bytes().splitlines(keepends=True)
    kept = lines[:3]  # header + points 0 and 1
    partial = lines[4][: len(lines[4]) // 2]  # point 3, killed mid-write
    (out / "study.csv").write_bytes(b"".join(kept) + partial)
    cnt = Counter()
    res2 = run_study(fast_cfg(), out, progress=cnt)
    assert res2.computed == 2 and res2.resumed == 2 and res2.dropped_lines == 1
    assert len(cnt.rows) == 2
    assert sorted(r["index"] for r in cnt.rows) == [2, 3]
    assert res2.tune_calls >= 2
    rows = csv_rows(out / "study.csv")
    assert [int(r["index"]) for r in rows] == [0, 1, 2, 3]
    assert all(r["status"] == "verified" for r in rows)
    old = csv_rows(res.csv_path)
    for a, b in zip(old[:2], rows[:2], strict=True):
        assert a == b  # resumed rows untouched
    for a, b in zip(old[2:], rows[2:], strict=False):
        assert float(b["objective_exact"]) == pytest.approx(float(a["objective_exact"]),
                                                           rel=1e-3)
    # point 2 starts from the finished point 1's gains
    assert rows[2]["warm_started"] == "true"
    # again: nothing to do
    cnt = Counter()
    res3 = run_study(fast_cfg(), out, progress=cnt)
    assert res3.computed == 0 and res3.tune_calls == 0 and cnt.rows == []
    assert csv_rows(out / "study.csv") == rows


def test_resume_drops_malformed_lines_and_refuses_another_study(base_run, tmp_path):
    res, _ = base_run
    out = tmp_path / "out"
    shutil.copytree(res.out_dir, out)
    with open(out / "study.csv", "ab") as fh:
        fh.write(b"garbage,1,2\n")
    st = read_study_csv(out / "study.csv")
    assert len(st.rows) == 4 and st.dropped == 1 and not st.partial_last
    res2 = run_study(fast_cfg(), out)
    assert res2.computed == 0 and res2.dropped_lines == 1
    assert len(csv_rows(out / "study.csv")) == 4
    # another objective: other point ids -> refused, the CSV is left alone
    before = (out / "study.csv").read_bytes()
    with pytest.raises(ConfigError, match=r"^--out: .*study.csv holds 4 rows that are not "
                                          r"points of this study"):
        run_study(fast_cfg(objective={"criterion": "itae"}), out)
    # another sweep field: other columns -> refused
    with pytest.raises(ConfigError, match=r"^--out: .*holds a study with other columns"):
        run_study(fast_cfg({"sweep": [{"field": "plant.delay", "values": [0.3]}],
                            "polish": False}), out)
    assert (out / "study.csv").read_bytes() == before


def test_interrupt_leaves_a_valid_resumable_csv(tmp_path):
    out = tmp_path / "out"

    def stop_after_two(ev: StudyProgress) -> None:
        if ev.computed == 2:
            raise KeyboardInterrupt

    with pytest.raises(StudyInterrupted) as exc:
        run_study(fast_cfg(), out, progress=stop_after_two)
    assert exc.value.result.done == 2 and exc.value.result.exit_code == 130
    rows = csv_rows(out / "study.csv")
    assert len(rows) == 2 and all(r["status"] == "verified" for r in rows)
    assert (out / "study.csv").read_bytes().endswith(b"\n")
    res = run_study(fast_cfg(), out)
    assert res.computed == 2 and res.resumed == 2 and res.done == 4


def test_parallel_workers_give_the_same_gains(base_run, tmp_path):
    res1, _ = base_run
    res2 = run_study(fast_cfg(), tmp_path / "out", workers=2)
    assert res2.workers == 2 and res2.computed == 4
    one = {r["point_id"]: r for r in res1.rows}
    workers = set()
    for r in res2.rows:
        a = one[r["point_id"]]
        assert r["status"] == a["status"] == "verified"
        for g in ("kp", "ki"):
            assert r[g] == pytest.approx(a[g], rel=2e-3)
        assert r["objective_exact"] == pytest.approx(a["objective_exact"], rel=1e-4)
        workers.add(r["worker"])
    assert len(workers) == 2 and f":{os.getpid()}" not in "".join(workers)
    assert [int(r["index"]) for r in csv_rows(res2.csv_path)] == [0, 1, 2, 3]


def test_infeasible_and_failed_points_are_rows(tmp_path, monkeypatch, capsys):
    # max_settling_time 0.2 s < theta = 0.3 s: provably infeasible (a result, exit 0)
    study = {"sweep": [{"field": "constraints.max_settling_time", "values": [0.2, 5.0]}],
             "polish": False, "workers": 1}
    res = run_study(fast_cfg(study), tmp_path / "a")
    st = [r["status"] for r in res.rows]
    assert st == ["infeasible", "verified"]
    assert "max_settling_time" in res.rows[0]["message"]
    assert res.exit_code == 0
    # a point whose tune raises is an "error: ..." row (exit 1), retried on resume
    import optune.study.solve as solve  # the module that looks tune up

    real = solve.tune

    def flaky(plant, spec, **kw):
        if abs(plant.theta - 0.5) < 1e-12:
            raise RuntimeError("boom")
        return real(plant, spec, **kw)

    monkeypatch.setattr(solve, "tune", flaky)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(fast_raw({"sweep": [{"field": "plant.delay",
                                                        "values": [0.3, 0.5]}],
                                             "polish": False, "workers": 1})))
    assert study_main(str(path), str(tmp_path / "b"), [], True) == 1
    rows = csv_rows(tmp_path / "b" / "study.csv")
    assert [r["status"] for r in rows] == ["verified", "error: RuntimeError: boom"]
    monkeypatch.setattr(solve, "tune", real)
    assert study_main(str(path), str(tmp_path / "b"), [], False) == 0
    out = capsys.readouterr().out
    assert "OK: 2/2 points" in out and "resumed 1" in out
    rows = csv_rows(tmp_path / "b" / "study.csv")
    assert [r["status"] for r in rows] == ["verified", "verified"]


def test_constraint_sweep_draws_pareto_fronts(tmp_path):
    study = {"sweep": [{"field": "constraints.max_sensitivity", "values": [1.4, 1.8]},
                       {"field": "constraints.max_overshoot_pct", "values": [5]}],
             "polish": False, "workers": 1}
    res = run_study(fast_cfg(study), tmp_path / "out")
    assert res.exit_code == 0
    names = {p.name for p in res.figures}
    assert {"pareto_ms.png", "pareto_overshoot.png", "gains_vs_max_sensitivity.png",
            "gains_vs_max_overshoot_pct.png"} <= names
    assert "baseline_ratio.png" not in names
    j = [r["objective_exact"] for r in res.rows]
    assert j[0] > j[1]  # a tighter M_s costs performance


def test_without_baselines_and_with_small_chunks(tmp_path):
    study = {"sweep": [{"field": "plant.delay_ratio", "values": [0.2, 0.3, 0.4]}],
             "polish": False, "workers": 1, "baselines": False, "chunk_size": 2}
    res = run_study(fast_cfg(study), tmp_path / "out")
    assert res.exit_code == 0
    header = next(csv.reader(open(res.csv_path)))
    assert not any(h.startswith(("simc-tight.", "amigo.")) for h in header)
    assert {p.name for p in res.figures} == {"gains_vs_delay_ratio.png"}
    # chunks [0, 1] and [2]: the head of each chunk runs the full multi-start
    assert [r["warm_started"] for r in res.rows] == [False, True, False]


def test_filter_factor_sweep_replaces_a_filter_in_seconds():
    cfg = fast_cfg({"sweep": [{"field": "controller.derivative_filter.n", "values": [5, 20]}]},
                   controller={"type": "pid", "derivative_filter": 0.01})
    pts = plan_points(cfg)
    assert [parse_config(p.raw).controller.filter_n for p in pts] == [5.0, 20.0]
    assert all(parse_config(p.raw).controller.tf is None for p in pts)


def test_missing_distributed_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    study = fast_raw()["study"] | {"executor": "dask", "scheduler": "tcp://127.0.0.1:8786"}
    with pytest.raises(ConfigError, match=r"^study.executor: dask needs the optional "
                                          r"dependency .*pip install 'optune\[dask\]'"):
        run_study(fast_cfg(study), tmp_path / "out")


def test_progress_bar_renders_done_total_rate(tmp_path):
    import io

    buf = io.StringIO()
    bar = ProgressBar(buf, interval=0.0)
    bar(StudyProgress(done=0, total=4, computed=0, elapsed_s=0.0, rate=0.0, eta_s=None))
    bar(StudyProgress(done=3, total=4, computed=2, elapsed_s=4.0, rate=0.5, eta_s=2.0,
                      row={}))
    text = buf.getvalue()
    assert "0/4 points" in text and "3/4 points" in text and "0.50 pt/s" in text
    assert "ETA 2s" in text and "(1 resumed)" in text


# ============================================================================ shipped configs
@pytest.mark.parametrize("name,size", [("study_theta_ratio", 20), ("study_pareto_ms", 9),
                                       ("study_overshoot", 6), ("study_robustness", 11)])
def test_shipped_configs_validate(name, size):
    cfg = load_config(CONFIGS / f"{name}.yaml")
    st = parse_study(cfg.study)
    assert st.size == size
    assert len(plan_points(cfg, st)) == size


TINY = {
    "study_theta_ratio": "study.sweep=[{field: plant.delay_ratio, values: [0.3, 0.5]}]",
    "study_pareto_ms": "study.sweep=[{field: constraints.max_sensitivity, values: [1.6, 1.8]}]",
    "study_overshoot": "study.sweep=[{field: constraints.max_overshoot_pct, values: [2, 5]}]",
    "study_robustness": "study.sweep=[{field: plant.uncertainty.delay, values: [0, 0.1]}]",
}


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_configs_run_tiny(name, tmp_path, capsys):
    # two points each, in-process, without the (slow) exact polish
    rc = study_main(str(CONFIGS / f"{name}.yaml"), str(tmp_path / name),
                    [TINY[name], "study.workers=1", "study.polish=false"], True)
    rows = csv_rows(tmp_path / name / "study.csv")
    assert rc == 0, [r["status"] + r["message"] for r in rows]
    assert len(rows) == 2 and all(r["status"] == "verified" for r in rows)
    assert (tmp_path / name / "study.md").exists()


# ============================================================================ Ctrl-C, processes
def test_sigint_stops_workers_and_exits_130(tmp_path):
    cfg = tmp_path / "s.yaml"
    # chunks of 2 points: rows reach the CSV every two points, so the interrupt lands while
    # most of the points are still to do (with the default chunks a worker's rows arrive
    # together and the study could finish before the signal); 100 points, so that a stall
    # of this test's polling on a loaded machine cannot let the study finish first (the
    # interrupt comes after the first rows: the count costs nothing)
    n = 100
    raw = fast_raw({"sweep": [{"field": "plant.delay_ratio",
                               "logspace": {"start": 0.1, "stop": 3.0, "num": n}}],
                    "polish": False, "workers": 2, "chunk_size": 2})
    cfg.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    code = textwrap.dedent(f"""
        import sys
        from optune.cli import study_main
        sys.exit(study_main({str(cfg)!r}, {str(out)!r}, [], True))
    """)
    # SIGINT at its default in the child whatever this process inherited: a test run started
    # in the background by a non-interactive shell (`pytest &`) ignores SIGINT, its children
    # inherit that, and a Python started with SIGINT ignored never raises KeyboardInterrupt
    # (the study then ran to the end, exit 0)
    proc = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    csv_path = out / "study.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if csv_path.exists() and len(csv_path.read_bytes().splitlines()) >= 3:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err and err.count("\n") == 1
    rows = csv_rows(csv_path)
    assert 2 <= len(rows) < n
    assert csv_path.read_bytes().endswith(b"\n")
    assert len({r["point_id"] for r in rows}) == len(rows)
    # no orphaned worker keeps writing
    size = csv_path.stat().st_size
    time.sleep(1.5)
    assert csv_path.stat().st_size == size


# ============================================================================ dask
def _distributed():
    """dask.distributed; the test extra installs it, so CI (``CI`` set) never skips."""
    if os.environ.get("CI"):
        import distributed

        return distributed
    return pytest.importorskip("distributed")


def test_dask_executor_on_a_local_cluster(base_run, tmp_path):
    distributed = _distributed()
    import psutil  # a dependency of distributed

    res1, _ = base_run
    me = psutil.Process()
    children_before = {c.pid for c in me.children(recursive=True)}
    import dask

    # scratch space (dask-scratch-space/) in tmp_path, not in the system's temporary folder
    with dask.config.set({"temporary-directory": str(tmp_path / "dask")}), \
            distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                     dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        study = fast_raw()["study"] | {"executor": "dask", "scheduler": address}
        cnt = Counter()
        res = run_study(fast_cfg(study), tmp_path / "out", progress=cnt)
    assert res.executor == "dask" and res.computed == 4 and res.exit_code == 0
    assert len(cnt.rows) == 4
    one = {r["point_id"]: r for r in res1.rows}
    for r in res.rows:
        assert r["status"] == "verified"
        assert r["objective_exact"] == pytest.approx(one[r["point_id"]]["objective_exact"],
                                                     rel=1e-4)
    assert f":{os.getpid()}" not in "".join(r["worker"] for r in res.rows)
    assert [int(r["index"]) for r in csv_rows(res.csv_path)] == [0, 1, 2, 3]
    assert not (tmp_path / ".out.lock").exists()
    # the cluster leaves no process and no listening port behind
    deadline = time.monotonic() + 30
    while True:
        # (multiprocessing's resource tracker, started once per interpreter, stays on
        # until the interpreter exits: not the cluster's)
        left = [c for c in me.children(recursive=True)
                if c.pid not in children_before and c.is_running()
                and c.status() != psutil.STATUS_ZOMBIE
                and "resource_tracker" not in " ".join(c.cmdline())]
        if not left or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    assert not left, [(c.pid, c.cmdline()) for c in left]
    host, port = address.removeprefix("tcp://").rsplit(":", 1)
    with pytest.raises(OSError):
        socket.create_connection((host, int(port)), timeout=5).close()


def test_dask_unreachable_scheduler_is_bad_input(tmp_path, monkeypatch):
    _distributed()
    monkeypatch.setattr("optune.study.execute.DASK_CONNECT_TIMEOUT", "2s")
    study = fast_raw()["study"] | {"executor": "dask", "scheduler": "tcp://127.0.0.1:9"}
    with pytest.raises(ConfigError, match=r"^study.scheduler: cannot connect to "):
        run_study(fast_cfg(study), tmp_path / "out")
    assert not (tmp_path / ".out.lock").exists()


# ============================================================================ the out folder
def test_a_second_writer_of_a_study_folder_is_refused(base_run, tmp_path, capsys):
    """The study holds the lock every optune writer takes (optune.io.publish): while it is
    held, another study (or tune, compare, reproduce) on the folder is refused at once
    and the resumable CSV is untouched; after release the study resumes normally."""
    from optune.io.publish import OutputDir, lock_path

    res, _ = base_run
    out = tmp_path / "out"
    shutil.copytree(res.out_dir, out)
    before = (out / "study.csv").read_bytes()
    with OutputDir(out):
        with pytest.raises(ConfigError, match=r"^--out: .* is in use by another optune run "
                                              rf"\(pid {os.getpid()}\)"):
            run_study(fast_cfg(), out)
        cfg = tmp_path / "s.yaml"
        cfg.write_text(yaml.safe_dump(fast_raw()))
        assert study_main(str(cfg), str(out), [], True) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "in use by another optune run" in err
        assert (out / "study.csv").read_bytes() == before
    res2 = run_study(fast_cfg(), out)
    assert res2.resumed == 4 and res2.computed == 0
    assert not lock_path(out).exists()
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]


def test_figures_say_when_groups_are_cut():
    """More groups than a figure draws: the figure says so instead of dropping them."""
    rows = [{"status": "verified", "objective_exact": 1.0 + 0.01 * i, "ms": 1.5, "kp": 1.0,
             "ki": 1.0, "kd": 0.0, "constraints.max_sensitivity": 1.5 + 0.01 * i,
             "constraints.max_overshoot_pct": float(i % 3), "g": i // 3}
            for i in range(36)]
    fig = pareto_ms_figure(rows, fields=["constraints.max_sensitivity", "g"])
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert any("first 8 of 12 groups" in t for t in texts), texts
    fig = pareto_ms_figure(rows[:6], fields=["constraints.max_sensitivity", "g"])
    assert not any("groups drawn" in t.get_text() for ax in fig.axes for t in ax.texts)


def test_a_product_too_large_for_int64_is_refused():
    """Four axes of 65536 points: 2^64 points. The size is exact (it once wrapped to 0 and
    the study tried to plan them all)."""
    axes = [{"field": f, "linspace": {"start": 1.0, "stop": 2.0, "num": 65536}}
            for f in ("plant.gain", "plant.time_constant", "plant.delay",
                      "constraints.max_overshoot_pct")]
    with pytest.raises(ConfigError) as exc:
        parse_study({"sweep": axes, "mode": "product"})
    assert "at most 100000 points, got 18446744073709551616" in str(exc.value)


# ============================================================================ robust points
def test_zipped_axes_may_repeat_values_but_not_points():
    zipped = {"mode": "zip", "sweep": [
        {"field": "plant.uncertainty.delay", "values": [0.1, 0.2, 0.1, 0.2]},
        {"field": "plant.uncertainty.gain", "values": [0, 0, 0.1, 0.2]}]}
    pts = plan_points(fast_cfg(zipped))
    assert [(p.value("plant.uncertainty.delay"), p.value("plant.uncertainty.gain"))
            for p in pts] == [(0.1, 0), (0.2, 0), (0.1, 0.1), (0.2, 0.2)]
    unc = parse_config(pts[2].raw).uncertainty
    assert (unc.gain, unc.delay) == (0.1, 0.1)
    with pytest.raises(ConfigError, match=r"study.sweep\[0\].values\[2\]: must not repeat"):
        parse_study({**zipped, "mode": "product"})
    same = {"mode": "zip", "sweep": [{"field": "plant.uncertainty.delay", "values": [0.1, 0.1]},
                                     {"field": "plant.uncertainty.gain", "values": [0, 0]}]}
    with pytest.raises(ConfigError, match="give the same configuration"):
        plan_points(fast_cfg(same))


def test_a_bad_swept_uncertainty_names_the_axis_and_the_field():
    st = {"sweep": [{"field": "plant.uncertainty.delay", "values": [0.1, 1.5]}]}
    with pytest.raises(ConfigError, match=r"^study.sweep\[0\].values\[1\]: "
                                          r"plant.uncertainty.delay: must be a relative"):
        plan_points(fast_cfg(st))


def test_a_nominal_study_has_no_robust_columns(base_run):
    res, _ = base_run
    header = next(csv.reader(open(res.csv_path, newline="")))
    assert "price_of_robustness" not in header and "uncertain" not in header
    assert not any("price_of_robustness" in r for r in res.rows)
    assert not (res.out_dir / "robustness.png").exists()


def test_robust_study_rows_hold_the_price_of_robustness(tmp_path):
    st = {"sweep": [{"field": "plant.uncertainty.delay", "values": [0, 0.1]}],
          "polish": True, "workers": 1}
    cfg = fast_cfg(st, constraints={"max_overshoot_pct": 0.0},
                   baselines=["imc", "simc-tight"])
    res = run_study(cfg, tmp_path / "rob")
    rows = csv_rows(res.csv_path)
    assert [r["status"] for r in rows] == ["verified", "verified"], [r["message"] for r in rows]
    nominal, box = rows
    assert nominal["uncertain"] == "" and float(nominal["box_size"]) == 0.0
    assert float(nominal["price_of_robustness"]) == 1.0 and nominal["robust_rounds"] == "0"
    assert box["uncertain"] == "delay" and float(box["box_size"]) == pytest.approx(0.1)
    assert box["verified_robust"] == "true" and int(box["robust_rounds"]) >= 1
    assert int(box["grid_size"]) == 5 and int(box["plants_checked"]) >= 5
    # the same nominal optimum both times; zero overshoot on the box costs performance
    assert float(box["nominal_optimum_objective"]) == pytest.approx(
        float(nominal["objective_exact"]), rel=1e-4)
    price = float(box["price_of_robustness"])
    assert price > 1.0
    assert price == pytest.approx(float(box["nominal_objective"])
                                  / float(box["nominal_optimum_objective"]), rel=1e-9)
    assert float(box["worst_overshoot_pct"]) <= 1e-3
    assert box["nominal_optimum_robust"] == "false"
    assert (res.out_dir / "robustness.png").exists()
    md = (res.out_dir / "study.md").read_text(encoding="utf-8")
    assert "## Robustness" in md and "robustness.png" in md


# ============================================================================ zip figures
#: study_robustness.yaml's zip: the delay's box alone, then all three together
ZIP_FIELDS = ["plant.uncertainty.delay", "plant.uncertainty.gain",
              "plant.uncertainty.time_constant"]
ZIP_DELAY = [0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.05, 0.1, 0.15, 0.2, 0.3]
ZIP_GAIN = [0, 0, 0, 0, 0, 0, 0.05, 0.1, 0.15, 0.2, 0.3]


def _zip_rows() -> list[dict]:
    rows = []
    for i, (d, g) in enumerate(zip(ZIP_DELAY, ZIP_GAIN, strict=True)):
        rows.append({"index": i, "status": "verified", "objective_exact": 0.1 + d + 2 * g,
                     "ms": 1.8 - d - g, "kp": 2.6 - d - 3 * g, "ki": 2.3 - d, "kd": 0.29,
                     ZIP_FIELDS[0]: d, ZIP_FIELDS[1]: g, ZIP_FIELDS[2]: g,
                     "gain": 1.0, "time_constant": 1.0, "delay": 0.3,
                     "imc.objective": 2.7, "imc.ms": 1.16})
    # the rows come back in the order the workers finished them
    return rows[5:] + rows[:5]


def _optimum_lines(ax) -> list:
    return [ln for ln in ax.get_lines() if ln.get_label().startswith("optimum")]


def test_zip_runs_are_the_sub_sweeps_of_a_zip() -> None:
    runs = zip_runs(_zip_rows(), ZIP_FIELDS)
    assert [[r["index"] for r in rs] for _, rs in runs] == [list(range(6)), list(range(6, 11))]
    assert [label for label, _ in runs] == [
        "delay=0..0.3, gain=0, time_constant=0",
        "delay=0.05..0.3, gain=0.05..0.3, time_constant=0.05..0.3"]


def test_a_zip_study_draws_no_one_point_groups() -> None:
    """Issue 24 (15): the zip of study_robustness.yaml drew each point as a group of its
    own (11 legend entries of one point, "first 8 of 11 groups drawn"). Its lines are
    its two sub-sweeps; points on no line are counted at the figure's foot."""
    rows = _zip_rows()
    before = pareto_ms_figure(rows, fields=ZIP_FIELDS)           # grouped as a product
    assert all(len(ln.get_xdata()) == 1 for ln in _optimum_lines(before.axes[0]))
    fig = pareto_ms_figure(rows, fields=ZIP_FIELDS, baselines=["imc"], zipped=True)
    lines = _optimum_lines(fig.axes[0])
    assert [len(ln.get_xdata()) for ln in lines] == [6, 5]
    fig = gains_figure(rows, ZIP_FIELDS[0], fields=ZIP_FIELDS, zipped=True)
    for ax in fig.axes:
        assert [len(ln.get_xdata()) for ln in _optimum_lines(ax)] == [6, 5]
    # along the gain, the delay's sub-sweep does not move: not drawn, and said so
    fig = gains_figure(rows, ZIP_FIELDS[1], fields=ZIP_FIELDS, baselines=["imc"],
                       zipped=True)
    (line,) = _optimum_lines(fig.axes[0])
    assert list(line.get_xdata()) == ZIP_GAIN[6:]
    assert fig.get_supxlabel().startswith("6 points not drawn (gain is constant on their run")
    fig = robustness_figure([{**r, "box_size": max(r[f] for f in ZIP_FIELDS),
                              "uncertain": " ".join(k for k, f in zip(
                                  ("delay", "gain", "time_constant"), ZIP_FIELDS, strict=True)
                                  if r[f]), "price_of_robustness": 1.0, "worst_ms": 1.8,
                              "verified_robust": True} for r in rows],
                            fields=ZIP_FIELDS, zipped=True)
    assert sorted(len(ln.get_xdata()) for ln in fig.axes[0].get_lines()
                  if ln.get_label().startswith("uncertain")) == [6, 6]


def test_a_rule_has_its_colour_of_every_figure_in_the_study_figures() -> None:
    from matplotlib.colors import to_hex

    from optune.io.plot import PALETTE, rule_style

    rows = _pareto_rows([1.4, 1.6, 1.8], [0.3, 0.2, 0.1])
    for r in rows:
        r.update({"gain": 1.0, "time_constant": 1.0, "delay": 0.3, "imc.ms": 1.16,
                  "imc.objective": 2.7, "amigo.ms": 1.43, "amigo.objective": 0.49})
    ax = pareto_ms_figure(rows, fields=["constraints.max_sensitivity"],
                          baselines=["amigo", "imc"]).axes[0]
    by = {ln.get_label(): to_hex(ln.get_color()) for ln in ax.get_lines()}
    assert by["imc"] == to_hex(rule_style("imc")[0])
    assert by["amigo"] == to_hex(rule_style("amigo")[0])
    assert by["optimum"] == to_hex(PALETTE[0]) not in (by["imc"], by["amigo"])
    # the gains against a swept field: the rule's colour and line style of every figure
    for r in rows:
        r.update({"imc.kp": 0.56, "amigo.kp": 1.7})
    ax = gains_figure(rows, "constraints.max_sensitivity",
                      fields=["constraints.max_sensitivity"], baselines=["amigo", "imc"]).axes[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    for name in ("imc", "amigo"):
        color, ls = rule_style(name)
        assert (to_hex(lines[name].get_color()), lines[name].get_linestyle()) == (
            to_hex(color), ls)


def _pareto_rows(ms_values, objectives):
    return [{"status": "verified", "objective_exact": j, "ms": ms, "kp": 1.0, "ki": 1.0,
             "kd": 0.0, "constraints.max_sensitivity": round(ms, 3)}
            for ms, j in zip(ms_values, objectives, strict=True)]


@pytest.mark.parametrize("n", [5, 9, 25])
def test_pareto_labels_do_not_collide(n):
    """Points crowded at the flat end of the front (as M_s limits that are no longer
    active): every label drawn is clear of the others, of the points and of the legend,
    and inside the axes; a label with no room is left out."""
    from matplotlib.text import Annotation

    ms = np.concatenate([np.linspace(1.2, 1.75, n - n // 3), np.full(n // 3, 1.8)])
    ms = ms + np.linspace(0.0, 0.003, n)
    rows = _pareto_rows(ms, 0.1 + 0.5 * np.exp(-4.0 * (ms - 1.2)))
    fig = pareto_ms_figure(rows, fields=["constraints.max_sensitivity"])
    fig.canvas.draw()
    (ax,) = fig.axes
    labels = [t for t in ax.texts if isinstance(t, Annotation)]
    assert len(labels) >= min(n, 5)
    assert {t.get_text() for t in labels} <= {f"{r['constraints.max_sensitivity']:g}"
                                             for r in rows}
    boxes = [t.get_window_extent() for t in labels]
    for i, a in enumerate(boxes):
        assert not any(a.overlaps(b) for b in boxes[i + 1:]), labels[i].get_text()
        assert not a.overlaps(ax.get_legend().get_window_extent())
        frame = ax.get_window_extent()
        assert frame.x0 <= a.x0 and a.x1 <= frame.x1 and frame.y0 <= a.y0 and a.y1 <= frame.y1


# ============================================================================ plant classes
# Any plant field is sweepable, a list item by its index; plant.delay_ratio is theta over
# an SOPTD's larger lag and refused where no one time constant exists.
SOPTD_PLANT = {"type": "soptd", "gain": 1.0, "time_constants": [10.0, 2.0], "delay": 1.0}
TF_PLANT = {"type": "tf", "num": [-0.5, 1.0], "den": [2.0, 3.0, 1.0], "delay": 0.5}


def _plants(plant: dict, sweep: list) -> list:
    cfg = fast_cfg({"sweep": sweep}, plant=plant)
    return [(p.values, parse_config(p.raw).plant) for p in plan_points(cfg)]


def test_a_sweep_of_an_soptd_lag_plans_those_plants():
    got = _plants(SOPTD_PLANT, [{"field": "plant.time_constants.1", "values": [1, 4, 20]}])
    assert got == [((("plant.time_constants.1", 1),), SOPTD(1.0, (10.0, 1.0), delay=1.0)),
                   ((("plant.time_constants.1", 4),), SOPTD(1.0, (10.0, 4.0), delay=1.0)),
                   ((("plant.time_constants.1", 20),), SOPTD(1.0, (20.0, 10.0), delay=1.0))]


def test_a_product_of_transfer_function_coefficients_is_a_snake_walk():
    got = _plants(TF_PLANT, [{"field": "plant.num.0", "values": [-0.5, -1.0]},
                             {"field": "plant.den.2", "values": [1.0, 2.0]}])
    assert [(p.num, p.den) for _, p in got] == [
        ((-0.5, 1.0), (2.0, 3.0, 1.0)), ((-0.5, 1.0), (2.0, 3.0, 2.0)),
        ((-1.0, 1.0), (2.0, 3.0, 2.0)), ((-1.0, 1.0), (2.0, 3.0, 1.0))]


def test_a_sweep_of_the_plant_type_keeps_the_shared_keys():
    got = _plants({"gain": 1.0, "time_constant": 2.0, "delay": 0.5},
                  [{"field": "plant.type", "values": ["foptd", "iptd"]}])
    assert [p for _, p in got] == [FOPTD(1.0, 2.0, 0.5), IPTD(1.0, 0.5, time_constant=2.0)]


def test_delay_ratio_of_an_soptd_scales_its_larger_lag():
    got = _plants({**SOPTD_PLANT, "time_constants": [2.0, 8.0]},
                  [{"field": "plant.delay_ratio", "values": [0.1, 0.5]}])
    assert [p.theta for _, p in got] == [pytest.approx(0.8), pytest.approx(4.0)]
    period = {"type": "soptd", "gain": 1.0, "natural_period": 4.0, "damping": 0.5,
              "delay": 1.0}
    got = _plants(period, [{"field": "plant.delay_ratio", "values": [0.25]}])
    assert got[0][1].theta == pytest.approx(1.0)


@pytest.mark.parametrize("plant, kind", [({"type": "iptd", "gain": 0.2, "delay": 2.0}, "iptd"),
                                         (TF_PLANT, "tf")])
def test_delay_ratio_is_refused_without_one_time_constant(plant, kind):
    with pytest.raises(ConfigError) as info:
        _plants(plant, [{"field": "plant.delay_ratio", "values": [0.5]}])
    assert str(info.value) == (
        "study.sweep[0].values[0]: plant.delay_ratio: theta/tau is defined for type foptd "
        "(tau) and soptd (the larger lag tau1, or tau0), not for type "
        f"{kind}: sweep plant.delay")


@pytest.mark.parametrize("sweep, message", [
    ([{"field": "plant.den.0", "values": [2.0, -1.0]}],
     "study.sweep[0].values[1]: plant.den: unstable pole at s = 3.303; optune tunes stable "
     "plants or plants with one integrator (a pole at s = 0)"),
    ([{"field": "plant.num.2", "values": [1.0]}],
     "study.sweep[0].values[0]: --set: plant.num is a list of 2 items: '2' must be an index "
     "0..1 (from 'plant.num.2=1.0')"),
    ([{"field": "plant.time_constants.1", "values": [1.0]}],
     "study.sweep[0].values[0]: plant: unknown key 'time_constants'; valid keys for type tf "
     "are: num, den, delay, uncertainty, units, type (time_constants is a key of type "
     "soptd: give "
     "type: soptd)"),
])
def test_a_bad_plant_point_names_the_axis_and_the_field(sweep, message):
    with pytest.raises(ConfigError) as info:
        _plants(TF_PLANT, sweep)
    assert str(info.value) == message


def test_every_plant_key_is_sweepable_and_only_those():
    from optune.spec import PLANT_KEYS
    from optune.study.schema import is_sweepable
    for kind, keys in PLANT_KEYS.items():
        for key in keys:
            path = f"plant.{key}"
            assert is_sweepable(path) or all(is_sweepable(f"{path}.{i}") for i in (0, 1)), \
                (kind, path)
    assert is_sweepable("plant.type") and is_sweepable("plant.den.7")
    assert not is_sweepable("plant.time_constants.2") and not is_sweepable("plant.num.x")
    with pytest.raises(ConfigError, match=r"^study\.sweep\[0\]\.field: must be one of "
                                          r"plant\.gain, .*, plant\.num\.<i>, plant\.den\.<i>, "
                                          r"got 'plant\.nums\.0'$"):
        parse_study({"sweep": [{"field": "plant.nums.0", "values": [1]}]})


def test_the_rows_of_other_plants():
    from optune.study.rows import point_row
    cfg = fast_cfg({"sweep": [{"field": "plant.time_constants.0", "values": [4.0]}]},
                   plant=SOPTD_PLANT)
    pt = plan_points(cfg)[0]
    row = point_row(pt, parse_config(pt.raw))
    assert (row["gain"], row["time_constant"], row["delay"]) == (1.0, 4.0, 1.0)
    assert row["delay_ratio"] == pytest.approx(0.25)
    assert row["plant.time_constants.0"] == 4.0
    cfg = fast_cfg({"sweep": [{"field": "plant.num.0", "values": [-1.0]}]}, plant=TF_PLANT)
    pt = plan_points(cfg)[0]
    row = point_row(pt, parse_config(pt.raw))
    assert (row["gain"], row["time_constant"], row["delay"], row["delay_ratio"]) == \
        (1.0, None, 0.5, None)


def test_the_summary_describes_another_plant(tmp_path):
    from optune.study.markdown import study_markdown
    from optune.study.result import StudyResult
    cfg = fast_cfg({"sweep": [{"field": "plant.time_constants.1", "values": [1.0, 3.0]}]},
                   plant=SOPTD_PLANT)
    st = parse_study(cfg.study)
    pts = plan_points(cfg, st)
    res = StudyResult(out_dir=tmp_path, csv_path=tmp_path / "study.csv", md_path=None,
                      figures=[], rows=[{"plant.time_constants.1": 1.0, "kp": 2.0,
                                         "status": "verified"}],
                      points=pts, total=len(pts), computed=0,
                      resumed=0, tune_calls=0, dropped_lines=0, wall_time_s=0.0, workers=1,
                      executor="processes")
    md = study_markdown(res, cfg, st, [])
    assert "- Plant: G(s) = 1 e^(-1 s)/((10 s + 1)(2 s + 1)) (base), swept: " \
           "plant.time_constants.1\n" in md
    assert "| time_constants.1 | kp |" in md      # the column of a list item


def test_validate_counts_the_points_of_an_soptd_study(tmp_path, capsys):
    from optune.cli import main
    raw = fast_raw({"sweep": [{"field": "plant.time_constants.1", "values": [1, 2, 4]},
                              {"field": "plant.delay_ratio", "values": [0.1, 0.2]}]},
                   plant=SOPTD_PLANT)
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "; study: 6 points (product of plant.time_constants.1, plant.delay_ratio)" in \
        " ".join(out.split())     # wrapped at 100 columns


def test_a_soptd_study_sweeps_a_list_item_and_keeps_the_half_rule_baselines(tmp_path):
    """plant.time_constants.1 swept on an SOPTD; the FOPTD rules run on its half-rule
    model ("imc (half rule)") fill the rule's columns, with the half rule's gains
    (the IMC PI Kc = tau/(k (tau_c + theta)), tau_c = 1.5 tau, on the half rule's
    tau = 10 + tau2/2, theta = 1 + tau2/2)."""
    study = {"sweep": [{"field": "plant.time_constants.1", "values": [1.0, 2.0]}],
             "polish": False, "workers": 1}
    cfg = fast_cfg(study, plant={"type": "soptd", "gain": 1.0, "time_constants": [10.0, 2.0],
                                 "delay": 1.0}, baselines=["imc", "amigo"])
    res = run_study(cfg, tmp_path / "out")
    assert res.exit_code == 0
    rows = csv_rows(res.csv_path)
    assert [float(r["plant.time_constants.1"]) for r in rows] == [1.0, 2.0]
    for r, tau2 in zip(rows, (1.0, 2.0), strict=True):
        tau, theta = 10.0 + tau2 / 2, 1.0 + tau2 / 2
        assert float(r["imc.kp"]) == pytest.approx(tau / (1.5 * tau + theta), rel=1e-9)
        assert r["amigo.kp"] != ""


def test_an_unstable_point_reads_unstable_in_the_summary(tmp_path):
    """A point whose loop is unstable on the exact delay says so in study.md (as the
    robust tables do) instead of the overshoot it grew to within the horizon. The loop
    is made unstable independently of the tuner: kp = 8 exceeds the ultimate gain
    k_u = 5.8902 of 1 e^(-0.3 s)/(s + 1) (Enwerem & Okoro, Case 2), and the PI's integral
    only adds phase lag."""
    from dataclasses import replace

    from optune.analysis.verification import verify
    from optune.model import PID
    from optune.study.markdown import study_markdown
    from optune.study.result import StudyResult
    from optune.study.solve import SolveOptions, _result_row
    from optune.tuning import tune

    cfg = fast_cfg()
    spec = cfg.spec(polish=False)
    res = tune(cfg.plant, replace(spec, baselines=()))
    assert res.verified
    opts = SolveOptions(polish=False, baselines=False, baseline_names=())
    good: dict = {"plant.delay_ratio": 0.3}
    _result_row(good, res, opts)
    assert good["ms"] < math.inf
    bad_ver = verify(cfg.plant, PID(8.0, 1.0, 0.0), spec)
    bad: dict = {"plant.delay_ratio": 0.3}
    _result_row(bad, replace(res, verification=bad_ver, verified=False), opts)
    assert bad["ms"] == math.inf                 # unstable by Nyquist: M_s is inf
    assert bad["overshoot_pct"] > 100.0          # the number the summary used to print
    st = parse_study(cfg.study)
    pts = plan_points(cfg, st)
    bad["status"], good["status"] = "unverified", "verified"
    result = StudyResult(out_dir=tmp_path, csv_path=tmp_path / "study.csv", md_path=None,
                         figures=[], rows=[good, bad], points=pts, total=len(pts),
                         computed=0, resumed=0, tune_calls=0, dropped_lines=0,
                         wall_time_s=0.0, workers=1, executor="processes")
    md = study_markdown(result, cfg, st, [])
    table = md.split("## Points\n", 1)[1].strip().split("\n\n", 1)[0].splitlines()
    good_line, bad_line = table[2], table[3]
    assert "| unstable | unstable | unverified |" in bad_line
    assert "unstable" not in good_line
    # a robust point unstable on its set: the worst OV and M_s are not bounds
    robust = {**good, "price_of_robustness": 1.2, "worst_overshoot_pct": 1e6,
              "worst_ms": math.inf, "verified_robust": False}
    md = study_markdown(replace(result, rows=[robust]), cfg, st, [])
    line = md.split("## Robustness\n", 1)[1].strip().split("\n\n")[1].splitlines()[2]
    assert "| unstable | unstable |" in line
