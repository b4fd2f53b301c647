"""How the discrete scheme (19) depends on γ on the paper's problems (table in the README).

Run: python examples/gamma_sweep.py
"""

from pathlib import Path

import numpy as np

import mobile_ik as mi

HERE = Path(__file__).parent
SWEEPS = {
    "paper_fig2.toml": (0.2, 0.3, 0.35, 0.38, 0.4, 0.42, 0.45, 0.5, 1.0),
    "paper_fig3.toml": (0.02, 0.03, 0.05, 0.06, 0.08, 0.1, 0.2),
}

if __name__ == "__main__":
    print("| problem | γ | status | iterations | verified error | max abs λ | drift |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, gammas in SWEEPS.items():
        problem, settings = mi.load_problem(HERE / name)
        for gamma in gammas:
            r = mi.verify(mi.solve(problem, settings, gamma=gamma, max_iterations=2000))
            print(
                f"| {name} | {gamma} | {r.status.value} | {r.iterations} | {r.verified_error:.3g} "
                f"| {np.abs(r.lam).max():.4g} | {r.manifold_drift:.3g} |"
            )
