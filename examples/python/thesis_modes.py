"""Thesis Figure 7.1.3-5 from Python: the midpoint deflection of the arc
r = 343.8 mm, alpha0 = 0.5 deg in the validation flow, for m = 0 to 4 bending
modes, against the straight beam's exact static deflection (docs/python.md).

    PYTHONPATH=build/release/python python3 examples/python/thesis_modes.py [out.png]

One case file, varied in Python with Case.with_; each run's time series
comes back as NumPy arrays. Prints the deflection at 3 ms against the
analytic value, and draws the figure when matplotlib is there.
"""

import sys
from pathlib import Path

import fibreflow

HERE = Path(__file__).resolve().parent
CASE = HERE.parent / "thesis" / "fig713_r343.8mm_a0.5deg_m3.toml"
F_MAX = 9.6e-3  # N/m, k_n U* of the validation flow
EI = 1.0e-11    # N m^2


def beam_deflection(length):
    """The free straight beam's static midpoint deflection under the
    validation load: 7 F L^4 / (1920 EI)."""
    return 7.0 * F_MAX * length**4 / (1920.0 * EI)


def main(argv):
    base = fibreflow.load(CASE)
    length = base.check()["fibre"]["length"]
    analytic = beam_deflection(length)
    curves = {}
    print(f"{'m':>3} {'deflection at 3 ms (mm)':>24} {'over the static beam':>22}")
    for modes in range(5):
        result = fibreflow.run(base.with_(fibre={"modes": modes}))
        t = result.time_series["time_s"]
        d = -result.time_series["midpoint_deflection_m"]
        curves[modes] = (t, d)
        print(f"{modes:>3} {d[-1] * 1e3:>24.5f} {d[-1] / analytic:>22.5f}")
    print(f"static straight beam: {analytic * 1e3:.5f} mm")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return 0
    figure, axes = plt.subplots(figsize=(6, 4))
    for modes, (t, d) in curves.items():
        axes.plot(t * 1e3, d * 1e3, label=f"m = {modes}")
    axes.axhline(analytic * 1e3, color="k", ls="--", lw=0.8, label="static beam (exact)")
    axes.set_xlabel("time (ms)")
    axes.set_ylabel("midpoint deflection (mm)")
    axes.set_title("r = 343.8 mm, alpha0 = 0.5 deg (thesis Figure 7.1.3-5)")
    axes.legend()
    figure.tight_layout()
    out = Path(argv[1]) if len(argv) > 1 else Path("thesis_modes.png")
    figure.savefig(out, dpi=120)
    print(f"figure: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
