"""Plot the speed over time of examples/unicycle_rtr.toml's motion: the path's own timing (1 s)
against the export fitted to the example's limits, rest to rest (docs/guide/export.md).

Run: python examples/plot_fitted_motion.py [FIG.png]   (default: docs/export_speed.png)
It solves the example, exports both motions with `mobile-ik export` into a temporary folder,
reads them back and plots v(t) and the wheel speeds.  Needs matplotlib (pip install matplotlib).
"""

import argparse
import tempfile
from pathlib import Path

import numpy as np

import mobile_ik as mi
from mobile_ik.cli import main as cli
from mobile_ik.export import load_motions

HERE = Path(__file__).resolve().parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("figure", nargs="?", type=Path, default=HERE.parent / "docs" / "export_speed.png")
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problem, settings = mi.load_problem(HERE / "unicycle_rtr.toml")
    with tempfile.TemporaryDirectory() as folder:
        result_file, own_file, fitted_file = (Path(folder) / n for n in ("r.json", "own.json", "fitted.json"))
        mi.verify(mi.solve(problem, settings)).save(result_file)
        assert cli(["export", str(result_file), "--out", str(own_file)]) == 0
        fitted_args = ["--time-law", "rest", "--fit-limits", "--out", str(fitted_file)]
        assert cli(["export", str(result_file), *fitted_args]) == 0
        own, fitted = load_motions(own_file), load_motions(fitted_file)
    assert isinstance(own, mi.Motion) and isinstance(fitted, mi.Motion) and fitted.wheels is not None
    limit = problem.platform.drive["max_speed"]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), constrained_layout=True)
    top.plot(fitted.t, fitted.u[:, 0], label=f"fitted, rest to rest: {fitted.duration:.1f} s")
    top.axhline(limit, color="0.4", linestyle="--", linewidth=1, label=f"max_speed {limit:g} m/s")
    top.axhline(-limit, color="0.4", linestyle="--", linewidth=1)
    inset = top.inset_axes((0.06, 0.07, 0.32, 0.28))
    inset.plot(own.t, own.u[:, 0], color="C3")
    inset.set_title(f"the path's own timing: 1 s, peak {np.max(np.abs(own.u[:, 0])):.1f} m/s", fontsize=8)
    inset.tick_params(labelsize=7)
    top.set_ylabel("forward speed v, m/s")
    top.legend(loc="upper left", fontsize=8)
    for k, name in enumerate(fitted.wheel_names):
        bottom.plot(fitted.t, fitted.wheels[:, k], label=f"wheels.{name}")
    bottom.set_xlabel("t, s")
    bottom.set_ylabel("wheel speed, rad/s")
    bottom.legend(fontsize=8)
    fig.suptitle("examples/unicycle_rtr.toml: mobile-ik export --time-law rest --fit-limits", fontsize=10)
    fig.savefig(args.figure, dpi=110)
    print(f"wrote {args.figure}: fitted {fitted.duration:.4g} s ({fitted.fitted})")


if __name__ == "__main__":
    main()
