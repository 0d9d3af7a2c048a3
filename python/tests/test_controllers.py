"""Control laws written in Python, plugged into a platoon."""

import traceback

import numpy as np
import pytest

import mixplat
from test_step import stepped_states

# the ACC's parameters, given to the run and to the Python law alike
ACC = {"headway_s": 1.2, "lambda": 0.1, "standstill_m": 2.0,
       "cc": {"gain": 1.0, "max_accel": 1.5, "max_decel": 1.5}}
CRUISE_KMH = 100.0
MARGIN_MPS = 10.0


class PythonAcc:
    """The ACC law of docs/model.md (*Control laws*), written in Python:
    u = min(u_cc, u_acc), u_cc = clamp(-k_p (v - v_des), -b_cc, a_cc),
    u_acc = -((v - v_p) + lambda (H v + s0 - g)) / H with a radar target."""

    def __init__(self, p, desired_speed):
        self.p = p
        self.desired_speed = desired_speed

    def data_needs(self):
        return {"radar": True}

    def equilibrium_gap(self, speed):
        return self.p["standstill_m"] + self.p["headway_s"] * speed

    def desired_acceleration(self, inputs):
        p, cc = self.p, self.p["cc"]
        v = inputs.ego.speed
        u_cc = min(max(-cc["gain"] * (v - self.desired_speed), -cc["max_decel"]), cc["max_accel"])
        if inputs.radar is None:
            return u_cc
        h, lam, s0 = p["headway_s"], p["lambda"], p["standstill_m"]
        u_acc = -((v - inputs.radar.speed) + lam * (h * v + s0 - inputs.radar.gap)) / h
        return min(u_cc, u_acc)


def make(laws=None):
    """-AAA braking with the ACC parameters above (a Python law for some followers)."""
    return mixplat.Platoon(
        "-AAA",
        scenario={"kind": "braking", "follower_margin_mps": MARGIN_MPS},
        laws=laws,
        cruise_speed_kmh=CRUISE_KMH,
        controllers={"acc": ACC},
    )


def test_a_python_acc_follows_the_builtin_acc_trajectory_to_1e_12():
    desired = CRUISE_KMH * (1 / 3.6) + MARGIN_MPS
    builtin = stepped_states(make())
    law = PythonAcc(ACC, desired)
    python = stepped_states(make({2: law}))
    assert len(python) == len(builtin) > 500
    for key in ["x", "v", "a", "u"]:
        got = np.array([s[key] for s in python])
        expected = np.array([s[key] for s in builtin])
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12, err_msg=key)
    # the braking manoeuvre did move the law away from its equilibrium
    assert min(s["a"][2] for s in python) < -5.0


def test_the_inputs_carry_the_beacons_asked_for():
    seen = []

    class Recorder:
        letter = "X"

        def data_needs(self):
            return ["radar", "predecessor_beacon", "leader_beacon"]

        def desired_acceleration(self, inputs):
            seen.append(inputs)
            return 0.0

    p = mixplat.Platoon("-PLP", laws={3: Recorder()}, start_s=3.0)
    p.run_until(2.0)
    late = [i for i in seen if i.time_s >= 1.0]
    assert late and all(i.predecessor is not None and i.leader is not None for i in late)
    assert all(i.follower is None for i in seen), "not asked for"
    assert {i.predecessor.sender for i in late} == {2}
    # Plexe's 10 Hz beacons: never older than one interval (and a step)
    assert max(i.predecessor.age_s for i in late) <= 0.1 + 0.01 + 1e-9
    assert all(i.radar.gap > 0 and i.ego.speed > 0 for i in late)


def test_an_exception_in_a_law_stops_the_run_with_its_traceback():
    class Broken:
        def data_needs(self):
            return ["radar"]

        def desired_acceleration(self, inputs):
            if inputs.time_s >= 1.0:
                return self.gain_of(inputs)
            return 0.0

        def gain_of(self, inputs):
            return 1.0 / 0.0

    p = mixplat.Platoon("-AAA", laws={2: Broken()})
    with pytest.raises(ZeroDivisionError) as err:
        p.run_until(10.0)
    frames = [f.name for f in traceback.extract_tb(err.value.__traceback__)]
    assert "desired_acceleration" in frames and "gain_of" in frames
    assert p.finished
    assert p.time == pytest.approx(1.0)


def test_a_non_finite_answer_is_a_run_error():
    class NaNLaw:
        def data_needs(self):
            return []

        def desired_acceleration(self, inputs):
            return float("nan")

    p = mixplat.Platoon("-AA", laws={1: NaNLaw()})
    with pytest.raises(mixplat.RunError, match="V1"):
        p.finish()


def test_a_law_without_the_protocol_is_refused():
    with pytest.raises(mixplat.SetupError, match="desired_acceleration"):
        mixplat.Platoon("-AA", laws={1: object()})

    class BadNeeds:
        def data_needs(self):
            return ["lidar"]

        def desired_acceleration(self, inputs):
            return 0.0

    with pytest.raises(mixplat.SetupError, match="unknown need `lidar`"):
        mixplat.Platoon("-AA", laws={1: BadNeeds()})


def test_python_acc_laws_on_the_ring_give_the_builtin_ring_run():
    keys = dict(density_per_km=20.0, length_m=1000.0, warmup_s=10.0, measure_s=20.0, dt_s=0.1)
    asked = []

    def laws(vehicle):
        asked.append(vehicle)
        return PythonAcc(ACC, vehicle["desired_speed"])

    builtin = mixplat.Ring("acc", controllers={"acc": ACC}, **keys)
    python = mixplat.Ring("acc", laws=laws, controllers={"acc": ACC}, **keys)
    n = len(builtin.state()["x"])
    assert [v["id"] for v in asked] == list(range(n)), "every automated vehicle, by id"
    assert all(v["kind"] == "A" and v["platoon"] is None for v in asked)
    for t in (5.0, 15.0, 30.0):
        builtin.run_until(t)
        python.run_until(t)
        a, b = builtin.state(), python.state()
        for key in ("x", "v"):
            np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-12, err_msg=key)
        np.testing.assert_array_equal(b["lane"], a["lane"])
    a, b = builtin.finish(), python.finish()
    assert b["throughput_vph"] == a["throughput_vph"]


def test_an_exception_in_a_ring_law_or_its_factory_surfaces():
    class Late:
        def data_needs(self):
            return ["radar"]

        def desired_acceleration(self, inputs):
            if inputs.time_s > 2.0:
                raise RuntimeError("law gave up")
            return 0.0

    keys = dict(density_per_km=20.0, length_m=1000.0, warmup_s=1.0, measure_s=5.0, dt_s=0.1)
    r = mixplat.Ring("acc", laws=lambda v: Late() if v["id"] == 3 else None, **keys)
    with pytest.raises(RuntimeError, match="law gave up"):
        r.run_until(5.0)

    def factory(vehicle):
        raise KeyError("no law for this one")

    with pytest.raises(KeyError, match="no law"):
        mixplat.Ring("acc", laws=factory, **keys)


def test_a_study_with_python_acc_laws_in_the_acc_places_equals_the_builtin_study():
    desired = CRUISE_KMH * (1 / 3.6) + MARGIN_MPS
    asked = set()

    def laws(config, vehicle):
        asked.add((config, vehicle))
        return PythonAcc(ACC, desired) if config[vehicle] == "A" else None

    keys = dict(
        configs=["-PAL", "-ALA", "-LLA"],
        scenario={"kind": "braking", "follower_margin_mps": MARGIN_MPS},
        cruise_speed_kmh=CRUISE_KMH,
        controllers={"acc": ACC},
    )
    builtin = mixplat.study(**keys)
    python = mixplat.study(laws=laws, **keys)
    assert ("-AAA", 1) in asked, "the ACC baseline runs with the laws too"
    assert ("-PAL", 2) in asked
    for table in ("configs", "vehicles"):
        a, b = builtin.tables[table], python.tables[table]
        assert list(a.columns) == list(b.columns)
        for column in a.columns:
            if a[column].dtype == np.float64:
                np.testing.assert_allclose(b[column], a[column], rtol=0, atol=1e-12, err_msg=column)
            else:
                assert a[column].tolist() == b[column].tolist(), column


def test_an_exception_in_a_study_law_surfaces():
    class Broken:
        def data_needs(self):
            return ["radar"]

        def desired_acceleration(self, inputs):
            raise ValueError("broken law")

    with pytest.raises(ValueError, match="broken law"):
        mixplat.study(configs=["-PA"], laws=lambda c, i: Broken() if c[i] == "A" else None)
