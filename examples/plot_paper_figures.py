"""Regenerate the paper's Figs. 2 and 3 (path, error, controls, invariants) as PNG files.

Run: python examples/plot_paper_figures.py [FOLDER]     (default: docs/ of this repository)
Needs matplotlib (pip install matplotlib).
"""

import argparse
from pathlib import Path

import mobile_ik as mi
from mobile_ik import plots

HERE = Path(__file__).resolve().parent

#: What the paper reports for each figure (iterations, final task-space error).
PAPER = {"paper_fig2": (2, 50, 9.18774e-11), "paper_fig3": (3, 500, 1.46634e-10)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", nargs="?", type=Path, default=HERE.parent / "docs")
    args = parser.parse_args()
    args.folder.mkdir(parents=True, exist_ok=True)
    for name, (number, paper_iterations, paper_error) in PAPER.items():
        problem, settings = mi.load_problem(HERE / f"{name}.toml")
        result = mi.solve(problem, settings)
        q0 = ", ".join(f"{v:g}" for v in problem.q0)
        title = (
            f"Fig. {number}: car + RTR arm from q0 = ({q0}), x0 = (π/2, 0.5, π/2), γ = {settings.gamma:g}\n"
            f"mobile_ik: {result.status.value} in {result.iterations} iterations, error {result.error:.5g}"
            f"   (paper: {paper_iterations} iterations, error {paper_error:g})"
        )
        path = plots.save(result, args.folder / f"{name}.png", title=title)
        print(f"{path}: {result.status.value}, {result.iterations} iterations, error {result.error:.3e}")


if __name__ == "__main__":
    main()
