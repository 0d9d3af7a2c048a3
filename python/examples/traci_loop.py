"""A TraCI-style loop: step a platoon every 0.1 s and change V0's speed on the fly.

    python python/examples/traci_loop.py

`-PLG` cruises at 100 km/h; at t = 10 s V0 is told to hold 80 km/h, at t = 40 s to
brake at 2 m/s² for 3 s, then to hold 90 km/h. The loop prints speeds and gaps every
5 s, as a TraCI client polling `vehicle.getSpeed` would, and the smallest gaps seen.
"""

import mixplat

KMH = 1 / 3.6


def main() -> None:
    # the braking scenario's own manoeuvre is pushed past the end of this loop
    p = mixplat.Platoon("-PLG", scenario="braking", comm="plexe", seed=1, start_s=1000.0)
    step, t = 0.1, 0.0
    smallest = [float("inf")] * 3
    print(" t [s]   " + "  ".join(f"v{i} [km/h]" for i in range(4)) + "   gaps [m]")
    for k in range(1, 701):
        t = round(k * step, 10)
        if t == 10.0:
            p.set_leader_speed(80 * KMH)
        elif t == 40.0:
            p.set_leader_acceleration(-2.0)
        elif t == 43.0:
            p.set_leader_speed(90 * KMH)
        p.run_until(t)
        s = p.state()
        smallest = [min(m, g) for m, g in zip(smallest, s["gap"][1:])]
        if k % 50 == 0:
            speeds = "  ".join(f"{v / KMH:9.2f}" for v in s["v"])
            gaps = " ".join(f"{g:6.2f}" for g in s["gap"][1:])
            print(f"{t:6.1f}   {speeds}   {gaps}")
    print("smallest gaps V1..V3 [m]: " + " ".join(f"{g:.2f}" for g in smallest))
    assert min(smallest) > 0, "nobody collided"


if __name__ == "__main__":
    main()
