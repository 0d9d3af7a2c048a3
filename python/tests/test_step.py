"""The step API: stepping a run changes nothing, and V0 can be driven between steps."""

import threading
import time

import numpy as np
import pytest

import mixplat

DT = 0.01


def stepped_states(p, dt=DT):
    """The state after every control step, run one tick at a time (a horizon halfway
    between two ticks, so the tick at k·dt runs and the next does not)."""
    states = [p.state()]
    k = 0
    while True:
        p.run_until((k + 0.5) * dt)
        k += 1
        if p.finished:
            return states
        states.append(p.state())


def test_stepping_to_the_end_equals_the_trace_of_run_bit_for_bit():
    config = "-PLG"
    whole = mixplat.run(
        {"kind": "braking", "configs": [config], "seed": 1, "output": {"trace": True}}
    )
    trace = whole.trace
    p = mixplat.Platoon(config, scenario="braking", comm="plexe", seed=1)
    states = stepped_states(p)
    n = len(config)
    assert len(trace) == n * len(states), "one trace sample per step, and the same end"
    for column, key in [("x", "x"), ("v", "v"), ("a", "a"), ("u", "u"), ("gap", "gap")]:
        expected = trace[column].to_numpy().reshape(len(states), n)
        got = np.array([s[key] for s in states])
        np.testing.assert_array_equal(got, expected, err_msg=column)
    # and its metrics are those of the study's vehicles.csv row by row
    metrics = p.finish()
    study = mixplat.study(configs=[config], seed=1).vehicles
    rows = study[study["config"] == config]
    assert rows["vehicle"].tolist() == [1, 2, 3]
    for column in ["max_abs_acc", "min_gap", "beacons_lost", "max_age_s", "delta_rms", "delta_max"]:
        got = metrics["vehicles"][column].iloc[1:].tolist()
        assert got == rows[column].tolist(), column


def test_pieces_of_any_length_give_the_whole_run():
    whole = mixplat.Platoon("-GPLGA", scenario="sinusoidal", seed=3).run()
    p = mixplat.Platoon("-GPLGA", scenario="sinusoidal", seed=3)
    t = 0.0
    while not p.finished:
        t += 0.37
        p.run_until(t)
        assert p.time <= t + 1e-12
    stepped = p.finish()
    assert stepped["steps"] == whole["steps"] and stepped["end_time_s"] == whole["end_time_s"]
    assert stepped["max_total_gap"] == whole["max_total_gap"]
    assert stepped["vehicles"].equals(whole["vehicles"])
    with pytest.raises(mixplat.RunError, match="finished"):
        p.state()


def test_a_traci_style_loop_slows_the_leader_and_the_platoon_follows():
    p = mixplat.Platoon("-AAA", scenario="braking", start_s=1000.0)
    v0 = p.state()["v"][0]
    p.run_until(1.0)
    p.set_leader_speed(v0 - 5.0)
    p.run_until(120.0)
    v = p.state()["v"]
    np.testing.assert_allclose(v, v0 - 5.0, atol=1e-6)
    p.set_leader_acceleration(-1.0)
    p.run_until(121.0)
    a0 = p.state()["a"][0]
    assert -1.0 < a0 < -0.5, "towards the commanded -1 m/s² through the powertrain lag"


def test_a_ring_stepped_equals_the_ring_run():
    keys = dict(
        density_per_km=30.0,
        length_m=2000.0,
        warmup_s=20.0,
        measure_s=40.0,
        dt_s=0.1,
        lane_change={"model": "mobil"},
    )
    runs = mixplat.ring("eidm", **keys).runs
    r = mixplat.Ring("eidm", **keys)
    lanes_before = r.state()["lane"]
    seen = np.zeros(len(lanes_before), dtype=int)
    t = 0.0
    while not r.finished:
        t += 0.1
        r.run_until(t)
        lanes = r.state()["lane"]
        seen += lanes != lanes_before
        lanes_before = lanes
    state = r.state()
    np.testing.assert_array_equal(state["lane_changes"], seen)
    assert ((state["x"] >= 0) & (state["x"] < 2000.0)).all()
    so_far = r.lane_changes()
    assert so_far["left"] + so_far["right"] == seen.sum() > 0
    out = r.finish()
    assert out["throughput_vph"] == runs["throughput_vph"][0]
    assert out["mean_speed_kmh"] == runs["mean_speed_kmh"][0]
    lc = out["lane_changes"]
    assert (lc["left"] + lc["right"]) / len(seen) == runs["lane_changes_per_vehicle"][0]


def test_a_long_step_releases_the_gil():
    r = mixplat.Ring("eidm", density_per_km=30.0, length_m=4000.0, warmup_s=0.0, measure_s=600.0)
    counter = [0]
    stop = threading.Event()

    def count():
        while not stop.is_set():
            counter[0] += 1

    worker = threading.Thread(target=count)
    worker.start()
    try:
        time.sleep(0.05)
        before = counter[0]
        started = time.perf_counter()
        r.run_until(300.0)
        elapsed = time.perf_counter() - started
        during = counter[0] - before
    finally:
        stop.set()
        worker.join()
    assert elapsed > 0.05, "a step long enough to tell"
    assert during > 1000, f"the other thread counted only {during} during {elapsed:.2f} s"


def test_ctrl_c_interrupts_a_long_step_and_the_run_goes_on():
    import signal

    r = mixplat.Ring("eidm", density_per_km=30.0, length_m=4000.0, warmup_s=0.0, measure_s=36000.0)

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGALRM, interrupt)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.2)
        started = time.perf_counter()
        with pytest.raises(KeyboardInterrupt):
            r.run_until(36000.0)
        elapsed = time.perf_counter() - started
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    stopped_at = r.time
    assert 0.0 < stopped_at < 36000.0 and elapsed < 5.0
    assert not r.finished
    r.run_until(stopped_at + 10.0)
    assert r.time == pytest.approx(stopped_at + 10.0)
