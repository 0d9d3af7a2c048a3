"""The braking study for N = 4 (every configuration over P, L, G with its baselines),
from Python, to a matplotlib figure: each configuration's worst comfort change
Δa(c) against its worst safety change Δd(c), coloured by its efficiency η.

    python python/examples/braking_study.py [--out DIR]

writes DIR/braking_study.png (default results/python/) and prints the best and worst
configurations. Needs matplotlib.
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import mixplat  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/python", help="output folder")
    args = parser.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    res = mixplat.study(n=4, scenario="braking", alphabet="PLG", comm="plexe", seed=1)
    configs = res.configs  # one row per configuration (configs.csv)
    fig, ax = plt.subplots(figsize=(7, 5))
    points = ax.scatter(configs["delta_a"], configs["delta_d"], c=configs["eta"], cmap="viridis")
    for _, row in configs.iterrows():
        ax.annotate(row["config"], (row["delta_a"], row["delta_d"]), fontsize=7,
                    xytext=(3, 3), textcoords="offset points")
    ax.axhline(0.0, color="grey", linewidth=0.5)
    ax.axvline(0.0, color="grey", linewidth=0.5)
    ax.set_xlabel("Δa(c) [m/s²]  (worst follower; positive = more comfortable than ACC)")
    ax.set_ylabel("Δd(c) [m]  (worst follower; positive = safer than homogeneous)")
    ax.set_title("Braking, N = 4: comfort, safety and efficiency of mixed platoons")
    fig.colorbar(points, label="η (platoon length of ACC / of c)")
    fig.tight_layout()
    figure = out / "braking_study.png"
    fig.savefig(figure, dpi=120)

    best = configs.sort_values("eta", ascending=False).iloc[0]
    worst = configs.sort_values("delta_d").iloc[0]
    print(f"{len(configs)} configurations; most efficient {best['config']} (η = {best['eta']:.3f}),")
    print(f"least safe {worst['config']} (Δd = {worst['delta_d']:.3f} m at V{worst['delta_d_vehicle']})")
    print(f"wrote {figure}")


if __name__ == "__main__":
    main()
