"""A control law written in Python inside a mixed platoon.

    python python/examples/pd_controller.py

V2 of `-PAL` runs a PD law on the radar's gap error (constant time gap h, standstill
gap s0): u = k_p (g - s0 - h v) + k_d (v_p - v). The braking scenario runs with it and,
for comparison, with the built-in ACC in the same place; the script prints each
follower's smallest gap and largest |a|.
"""

import mixplat


class PdLaw:
    """u = k_p (g − s0 − h v) + k_d (v_p − v), on the radar alone."""

    letter = "D"

    def __init__(self, headway_s=0.8, standstill_m=2.0, kp=0.45, kd=1.2):
        self.h, self.s0, self.kp, self.kd = headway_s, standstill_m, kp, kd

    def data_needs(self):
        return ["radar"]

    def equilibrium_gap(self, speed):
        return self.s0 + self.h * speed

    def desired_acceleration(self, inputs):
        radar = inputs.radar
        if radar is None:  # nobody within range: hold the speed
            return 0.0
        v = inputs.ego.speed
        return self.kp * (radar.gap - self.s0 - self.h * v) + self.kd * (radar.speed - v)


def summary(metrics):
    v = metrics["vehicles"]
    return "  ".join(
        f"V{i}: gap ≥ {v['min_gap'][i]:5.2f} m, |a| ≤ {v['max_abs_acc'][i]:4.2f} m/s²"
        for i in range(1, len(v))
    )


def main() -> None:
    with_pd = mixplat.Platoon("-PAL", scenario="braking", laws={2: PdLaw()}).run()
    builtin = mixplat.Platoon("-PAL", scenario="braking").run()
    print("V2 = Python PD:", summary(with_pd))
    print("V2 = ACC:      ", summary(builtin))
    assert with_pd["collision"] is None, "the PD law keeps its distance"


if __name__ == "__main__":
    main()
