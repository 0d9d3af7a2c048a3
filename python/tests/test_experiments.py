"""Whole experiments: `mixplat.run`, `mixplat.study`, `mixplat.ring`."""

import math

import numpy as np
import pandas as pd
import pytest

import mixplat
from conftest import REPO, read_csv, same


def assert_table_equals_csv(table, expected, key_columns):
    """Every column of the CSV equals the table's, value for value (floats bit for bit)."""
    assert list(table.columns) == list(expected), "same columns, same order"
    assert len(table) == len(expected[key_columns[0]])
    for name, values in expected.items():
        got = table[name].tolist()
        bad = [(i, g, e) for i, (g, e) in enumerate(zip(got, values)) if not same(g, e)]
        assert not bad, f"column {name}: first differences {bad[:3]}"


def test_study_equals_the_braking_4cars_example(braking_example):
    res = mixplat.study(n=4, scenario="braking", alphabet="PLG", comm="plexe", seed=1)
    assert res.kind == "braking"
    configs = read_csv(braking_example / "configs.csv")
    vehicles = read_csv(braking_example / "vehicles.csv")
    assert len(configs["config"]) == 27, "every configuration of N = 4 over P, L, G"
    assert_table_equals_csv(res.configs, configs, ["config"])
    assert_table_equals_csv(res.vehicles, vehicles, ["config"])
    assert res.configs["delta_a"].dtype == np.float64


def test_the_scenario_file_runs_as_the_command_line_writes_it(braking_example, tmp_path):
    res = mixplat.run(REPO / "scenarios" / "braking_4cars.toml", out=tmp_path)
    assert res.name == "braking_4cars"
    names = sorted(p.rsplit("/", 1)[-1] for p in res.files)
    assert names == ["configs.csv", "figure_braking_n4.svg", "vehicles.csv"]
    for name in ["configs.csv", "vehicles.csv"]:
        assert (tmp_path / name).read_bytes() == (braking_example / name).read_bytes()
    assert "27 configurations" in res.report


def test_same_seed_same_tables_other_seed_other_phases():
    a = mixplat.study(n=3, alphabet="PLG", seed=7)
    b = mixplat.study(n=3, alphabet="PLG", seed=7)
    pd.testing.assert_frame_equal(a.vehicles, b.vehicles)
    c = mixplat.study(n=3, alphabet="PLG", seed=8)
    assert not a.vehicles.equals(c.vehicles), "other beacon phases, other numbers"


def test_a_dict_and_its_resolved_toml_give_the_same_study(tmp_path):
    doc = {"kind": "sinusoidal", "configs": ["-PLG", "-GGL"], "cruise_speed_kmh": 90.0}
    resolved = mixplat.resolve(doc)
    assert "cruise_speed_kmh = 90.0" in resolved
    path = tmp_path / "resolved.toml"
    path.write_text(resolved)
    a, b = mixplat.run(doc), mixplat.run(path)
    pd.testing.assert_frame_equal(a.configs, b.configs)
    assert a.configs["config"].tolist() == ["-PLG", "-GGL"]


def test_ring_run_tables():
    res = mixplat.ring(
        "eidm", density_per_km=30.0, length_m=2000.0, warmup_s=20.0, measure_s=40.0, dt_s=0.1
    )
    assert res.kind == "ring"
    runs, vol = res.runs, res.volatility
    assert len(runs) == 1
    vehicles = 30 * 2
    assert len(vol) == vehicles
    assert not runs["collided"][0]
    # the throughput cannot exceed the free-flow reference by much, and is positive
    assert 0 < runs["throughput_vph"][0] <= 1.1 * runs["free_flow_vph"][0]
    shares = [runs[f"lane_share_{k}"][0] for k in range(3)]
    assert math.isclose(sum(shares), 1.0, rel_tol=1e-12)
    # an all-human ring has no platoon shape: the n and r columns are empty (NaN)
    assert np.isnan(runs["n"][0]) and np.isnan(runs["r"][0])


def test_an_experiment_trace_is_one_table_with_a_config_column():
    res = mixplat.run(
        {
            "kind": "braking",
            "configs": ["-PL", "-LG"],
            "output": {"trace": True},
        }
    )
    trace = res.trace
    assert list(trace.columns) == ["config", "time_s", "vehicle", "lane", "x", "v", "a", "u", "gap"]
    assert set(trace["config"]) == {"-PL", "-LG"}
    first = trace[(trace["config"] == "-PL") & (trace["time_s"] == 0)]
    assert first["vehicle"].tolist() == [0, 1, 2]
    assert np.isnan(first["gap"].iloc[0]) and (first["gap"].iloc[1:] > 0).all()


def test_without_pandas_tables_are_numpy_arrays(monkeypatch):
    monkeypatch.setattr(mixplat, "_pd", None)
    res = mixplat.study(n=3, alphabet="PL")
    assert isinstance(res.configs, dict)
    assert isinstance(res.configs["eta"], np.ndarray)
    assert res.configs["eta"].dtype == np.float64
    monkeypatch.setattr(mixplat, "_np", None)
    res = mixplat.study(n=3, alphabet="PL")
    assert isinstance(res.configs["eta"], list)


def test_an_unknown_table_names_the_tables():
    res = mixplat.study(n=3, alphabet="PL")
    with pytest.raises(AttributeError, match="tables: configs, vehicles"):
        res.runs


def test_a_campaign_file_runs_its_grid():
    res = mixplat.run(REPO / "scenarios" / "smoke_sweep.toml")
    assert res.kind == "campaign"
    configs = res.configs
    # seeds 1, 2 × comm plexe, perfect (seed outside comm), 4 configurations of N = 3 over P, L
    assert len(configs) == 16
    assert configs["config"].tolist()[:4] == ["-PP", "-PL", "-LP", "-LL"]
    seed1_perfect, seed2_perfect = configs.iloc[4:8], configs.iloc[12:16]
    # perfect communication draws nothing from the seed: both seeds give the same runs
    pd.testing.assert_frame_equal(
        seed1_perfect.reset_index(drop=True), seed2_perfect.reset_index(drop=True)
    )
    worst = res.worst_cases
    assert len(worst) == 4 * 3, "worst Δa, worst Δd, best η per group"
    assert set(worst["comm"]) == {"plexe", "perfect"}


def test_a_library_experiment_runs_from_its_kind():
    res = mixplat.run({"kind": "ego_leader"})
    gaps = res.gaps
    assert gaps.columns[0] == "time_s"
    columns = [c for c in gaps.columns if c != "time_s"]
    assert (gaps[columns] > 0).all().all(), "no collision with or without the election"
    assert not gaps["gap_v3_election"].equals(gaps["gap_v3_no_election"])
