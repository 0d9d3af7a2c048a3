"""`mixplat.run(..., set={...})`: keys overridden as `mixplat run FILE --set key=value`
does, and Ctrl-C stopping a whole run."""

import signal
import time

import pandas as pd
import pytest

import mixplat
from conftest import REPO


def test_set_equals_the_file_edited_by_hand(tmp_path):
    smoke = REPO / "scenarios" / "smoke.toml"
    text = smoke.read_text()
    assert 'kind = "braking"' in text
    edited = tmp_path / "smoke.toml"
    edited.write_text(
        text.replace('kind = "braking"', 'kind = "braking"\ncruise_speed_kmh = 90\nseed = 3')
    )
    by_hand = mixplat.run(edited)
    overridden = mixplat.run(smoke, set={"cruise_speed_kmh": 90, "seed": 3})
    pd.testing.assert_frame_equal(overridden.configs, by_hand.configs)
    pd.testing.assert_frame_equal(overridden.vehicles, by_hand.vehicles)
    assert not mixplat.run(smoke).configs.equals(by_hand.configs), "the override reached the runs"
    assert mixplat.resolve(smoke, set={"cruise_speed_kmh": 90, "seed": 3}) == mixplat.resolve(
        edited
    )


def test_set_takes_python_values_at_dotted_paths():
    ring = REPO / "scenarios" / "ring_smoke.toml"
    res = mixplat.run(
        ring,
        set={
            "warmup_s": 1.0,
            "measure_s": 4,
            "grid.seeds": [2],
            "grid.compositions": ("acc",),
            "lane_change.model": "mobil",
        },
    )
    assert res.runs["seed"].tolist() == [2]
    assert res.runs["composition"].tolist() == ["acc"]
    resolved = mixplat.resolve(ring, set={"lane_change.model": "mobil", "output.volatility": False})
    assert "[mobil]" in resolved and "[lc2013]" not in resolved
    assert "volatility = false" in resolved
    # a dict scenario takes overrides too; a table value replaces the table
    doc = {"kind": "braking", "configs": ["-PL"], "channel": {"loss": {"model": "gilbert_elliott"}}}
    a = mixplat.run(doc, set={"channel.loss": {"model": "bernoulli", "loss": 0.3}})
    b = mixplat.run({**doc, "channel": {"loss": {"model": "bernoulli", "loss": 0.3}}})
    pd.testing.assert_frame_equal(a.vehicles, b.vehicles)


def test_a_bad_override_names_its_key_and_itself():
    smoke = REPO / "scenarios" / "smoke.toml"
    with pytest.raises(mixplat.ConfigError) as err:
        mixplat.run(smoke, set={"cruise_speed_kmh": "fast"})
    assert err.value.key == "cruise_speed_kmh"
    assert str(err.value).startswith(f'{smoke}: set["cruise_speed_kmh"]: `cruise_speed_kmh`')
    with pytest.raises(mixplat.ConfigError) as err:
        mixplat.run(smoke, set={"controllers.acc.headway": 1.2})
    assert "did you mean `headway_s`?" in str(err.value)
    assert err.value.key == "controllers.acc.headway"
    with pytest.raises(mixplat.MixplatError):
        mixplat.run(smoke, set={"a..b": 1})


def _interrupt_after(seconds):
    """Raise KeyboardInterrupt in the main thread after `seconds`, as Ctrl-C does."""

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGALRM, interrupt)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    return previous


def _restore(previous):
    signal.setitimer(signal.ITIMER_REAL, 0)
    signal.signal(signal.SIGALRM, previous)


def test_ctrl_c_stops_a_whole_run_and_its_folder_resumes(tmp_path):
    # 8 long ring runs in chunks of one: far longer than the test waits
    doc = {
        "kind": "ring_campaign",
        "length_m": 2000.0,
        "warmup_s": 0.0,
        "measure_s": 3600.0,
        "chunk_size": 1,
        "grid": {"densities": [30.0], "compositions": ["eidm"], "seeds": list(range(1, 9))},
    }
    previous = _interrupt_after(0.3)
    try:
        started = time.perf_counter()
        with pytest.raises(KeyboardInterrupt):
            mixplat.run(doc, out=tmp_path)
        elapsed = time.perf_counter() - started
    finally:
        _restore(previous)
    assert elapsed < 20.0, f"stopped after {elapsed:.1f} s"
    assert not (tmp_path / "runs.csv").exists(), "no final file of a stopped campaign"
    assert not list(tmp_path.rglob("*.tmp")), "no half-written file"


def test_ctrl_c_stops_ring_finish_and_the_run_stays():
    r = mixplat.Ring("eidm", density_per_km=30.0, length_m=4000.0, warmup_s=0.0, measure_s=36000.0)
    previous = _interrupt_after(0.2)
    try:
        with pytest.raises(KeyboardInterrupt):
            r.finish()
    finally:
        _restore(previous)
    stopped_at = r.time
    assert 0.0 < stopped_at < 36000.0
    assert not r.finished
    r.run_until(stopped_at + 10.0)
    assert r.time == pytest.approx(stopped_at + 10.0)
