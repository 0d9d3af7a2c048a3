"""Vehicle-updates per second of the Python package, the numbers of BENCHMARKS.md's
*From Python* section.

    python python/benches/step_rates.py [--repeat 3] [--n 8]

1. ``mixplat.study(n=N)``: the braking study of every configuration of N over P, L, G
   with its baselines (what ``braking_4cars --n N`` runs), through ``mixplat.run``, with
   the tables only and with ``out=DIR`` (the CSV files and the figure, as the example
   writes them); with ``--example PATH`` the Rust example binary is timed alternately
   on the same study (``PATH --n N --out DIR``).
2. One ``-PLP`` braking run: whole (``Platoon.run()``) and stepped from Python every
   0.1 s (``run_until`` + ``state()`` per step, as a TraCI client would).
3. ``-AAA`` braking with V2 running a Python ACC law (and the same run all built-in):
   the cost of one Python call per control tick.

Vehicle-updates are counted from the runs' own ``steps`` (steps × N per run).
"""

import argparse
import statistics
import subprocess
import tempfile
import time

import mixplat


def best_of(repeat, work):
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        work()
        times.append(time.perf_counter() - started)
    return statistics.median(times), min(times)


def study_updates(n):
    """Vehicle-updates of the study of N over PLG with its baselines, from each run's steps."""
    configs = mixplat.study(n=n).configs["config"].tolist()
    baselines = ["-" + k * (n - 1) for k in "APLG"]
    total = 0
    for config in configs + [b for b in baselines if b not in configs]:
        total += mixplat.Platoon(config).run()["steps"] * n
    return total, len(configs)


class PythonAcc:
    """The ACC law (docs/model.md, *Control laws*) with the default parameters."""

    def __init__(self, desired_speed):
        self.desired = desired_speed

    def data_needs(self):
        return ["radar"]

    def equilibrium_gap(self, speed):
        return 2.0 + 1.2 * speed

    def desired_acceleration(self, inputs):
        v = inputs.ego.speed
        u_cc = min(max(-(v - self.desired), -1.5), 1.5)
        radar = inputs.radar
        if radar is None:
            return u_cc
        return min(u_cc, -((v - radar.speed) + 0.1 * (1.2 * v + 2.0 - radar.gap)) / 1.2)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--n", type=int, default=8, help="study size N")
    parser.add_argument("--example", help="the braking_4cars release binary, timed alternately")
    args = parser.parse_args()

    updates, configs = study_updates(args.n)
    print(f"study N = {args.n}: {configs} configurations + baselines, {updates:.3e} vehicle-updates")
    py_times, py_file_times, rust_times = [], [], []
    for _ in range(args.repeat):
        started = time.perf_counter()
        mixplat.study(n=args.n)
        py_times.append(time.perf_counter() - started)
        with tempfile.TemporaryDirectory() as out:
            started = time.perf_counter()
            mixplat.study(n=args.n, out=out)
            py_file_times.append(time.perf_counter() - started)
        if args.example:
            with tempfile.TemporaryDirectory() as out:
                started = time.perf_counter()
                subprocess.run([args.example, "--n", str(args.n), "--out", out],
                               check=True, stdout=subprocess.DEVNULL)
                rust_times.append(time.perf_counter() - started)
    def show(what, times):
        median = statistics.median(times)
        print(f"  {what}: {median:.3f} s (median of {', '.join(f'{t:.3f}' for t in times)}) "
              f"= {updates / median:.3e} vehicle-updates/s")
        return median

    show("mixplat.study from Python, tables only", py_times)
    py = show("mixplat.study from Python, out=DIR (CSVs + figure, as the example)", py_file_times)
    if rust_times:
        rust = show("Rust example (its process, CSVs + figure)", rust_times)
        print(f"  Python / Rust wall time = {py / rust:.3f}")

    n = 4
    steps = mixplat.Platoon("-PLP").run()["steps"]
    whole, _ = best_of(args.repeat * 10, lambda: mixplat.Platoon("-PLP").run())
    print(f"-PLP braking: {steps} steps x {n} vehicles")
    print(f"  whole run(): {whole * 1e3:.3f} ms = {steps * n / whole:.3e} vehicle-updates/s")

    def stepped():
        p = mixplat.Platoon("-PLP")
        t = 0.0
        while not p.finished:
            t += 0.1
            p.run_until(t)
            p.state()
        p.finish()

    loop, _ = best_of(args.repeat * 10, stepped)
    calls = int(steps * 0.01 / 0.1) + 1
    print(f"  run_until every 0.1 s + state() ({calls} calls): {loop * 1e3:.3f} ms = "
          f"{steps * n / loop:.3e} vehicle-updates/s ({(loop - whole) / calls * 1e6:.1f} µs per call)")

    desired = 100 * (1 / 3.6) + 10.0
    builtin, _ = best_of(args.repeat * 10, lambda: mixplat.Platoon("-AAA").run())
    acc_steps = mixplat.Platoon("-AAA").run()["steps"]
    law, _ = best_of(args.repeat, lambda: mixplat.Platoon("-AAA", laws={2: PythonAcc(desired)}).run())
    print(f"-AAA braking, {acc_steps} steps x {n} vehicles:")
    print(f"  built-in: {builtin * 1e3:.3f} ms = {acc_steps * n / builtin:.3e} vehicle-updates/s")
    print(f"  V2 a Python ACC: {law * 1e3:.3f} ms = {acc_steps * n / law:.3e} vehicle-updates/s, "
          f"{(law - builtin) / acc_steps * 1e6:.2f} µs per Python call")


if __name__ == "__main__":
    main()
