"""Case E at five thrusts, run in parallel processes; alpha of tether 1 against deployed length.

    pip install ./python matplotlib
    python examples/thrust_study.py [--t-end 150] [--out docs/thrust_study.png]

The paper's case E runs to 750 s; the default here stops at 150 s (40 m deployed) to
keep the study to a minute or two. Pass --t-end 750 for the whole deployment.
"""

import argparse
from concurrent.futures import ProcessPoolExecutor

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import esail

THRUSTS_N = [0.0, 0.0025, 0.005, 0.0075, 0.01]


def study(args):
    thrust, t_end = args
    r = esail.run("E", set={"thrust.force_n": thrust, "integrator.t_end_s": t_end})
    ts = r.timeseries
    return thrust, r.status, ts["length_m_1"], ts["alpha_deg_1"]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--t-end", type=float, default=150.0, help="end time of each run (s)")
    p.add_argument("--out", default="thrust_study.png", help="PNG to write")
    a = p.parse_args()

    with ProcessPoolExecutor(max_workers=len(THRUSTS_N)) as pool:
        results = list(pool.map(study, [(f, a.t_end) for f in THRUSTS_N]))

    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=120)
    for thrust, status, length, alpha in results:
        ax.plot(length, alpha, label=f"{thrust * 1e3:g} mN ({status})")
    ax.set_xlabel("deployed length of tether 1 (m)")
    ax.set_ylabel("in-plane libration alpha of tether 1 (deg)")
    ax.set_title(f"Case E, thrust per tether varied (t_end = {a.t_end:g} s)")
    ax.grid(alpha=0.3)
    ax.legend(title="thrust")
    fig.tight_layout()
    fig.savefig(a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
