"""A campaign analysed in NumPy and drawn with matplotlib, and an avoider written in Python,
flown against guidance and held to the contract (docs/python.md walks through it).

Usage: PYTHONPATH=build/python python3 examples/python/analysis.py [OUT_DIR]
"""

import os
import sys

import matplotlib

matplotlib.use("Agg")  # files, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import saa  # noqa: E402


@saa.register_avoider
class Brake:
    """Slows to a stop while a threat is within its time-to-collision horizon, else flies the pilot."""

    name = "py_brake"
    horizon_s = 4.0

    def reset(self):
        pass

    def command(self, inp):
        t = inp.threats
        if len(t) and np.min(t.ttc_s) < self.horizon_s:
            return np.zeros(2)
        v = inp.pilot_velocity_mps
        speed = np.linalg.norm(v)
        return v if speed <= inp.r_max_mps else v * (inp.r_max_mps / speed)


def main(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    c = saa.campaign(encounters=300, avoiders="none,guidance,py_brake", progress=False)
    rec = c.records

    # Collision rate with its 95 % interval, straight from the report.
    for name, a in c.report["avoiders"].items():
        lo, hi = a["collision_rate_ci95"]
        print(f"{name:10s} collisions {a['collisions']:3d}/{a['runs']}  rate {a['collision_rate']:.3f}  [{lo:.3f}, {hi:.3f}]")

    # Paired on the same encounters: where the pilot alone collides, who resolves it?
    alone = rec[rec["avoider"] == "none"]
    for name in ("guidance", "py_brake"):
        mine = rec[rec["avoider"] == name]
        assert np.array_equal(mine["encounter"], alone["encounter"])
        resolved = np.sum(alone["collision"] & ~mine["collision"])
        induced = np.sum(~alone["collision"] & mine["collision"])
        print(f"{name:10s} resolves {resolved} of the pilot's {alone['collision'].sum()} collisions, induces {induced}")

    # Collisions by the critical object's class.
    for name in ("none", "guidance", "py_brake"):
        mine = rec[rec["avoider"] == name]
        classes, counts = np.unique(mine["object_class"][mine["collision"]], return_counts=True)
        print(f"{name:10s} collisions by class: " + ", ".join(f"{k} {n}" for k, n in zip(classes, counts)))

    # The distribution of the least separation, one curve per avoider.
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for name in ("none", "guidance", "py_brake"):
        d = np.sort(rec["min_rd_m"][rec["avoider"] == name])
        ax.step(d, np.arange(1, len(d) + 1) / len(d), where="post", label=name)
    ax.axvline(0.0, color="grey", lw=0.8)
    ax.set_xlim(-3, 10)
    ax.set_xlabel("min $R_d$ (m): below 0 is a collision")
    ax.set_ylabel("fraction of encounters")
    ax.legend()
    fig.tight_layout()
    figure = os.path.join(out_dir, "min_rd.png")
    fig.savefig(figure, dpi=120)
    print(f"figure: {figure}")

    # The Python avoider against the contract, as saa check-avoider would hold a plugin to it.
    check = saa.check_avoider("py_brake", cases=300)
    for p in check["properties"]:
        print(f"  {'PASS' if p['pass'] else 'FAIL'}  {p['property']:15s} {p['detail']}")
    print(f"py_brake was called {rec['solves'][rec['avoider'] == 'py_brake'].sum()} times")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "saa_python_example")
