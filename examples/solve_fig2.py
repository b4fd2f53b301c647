"""Solve the paper's Fig. 2 problem from Python and re-check the answer.

Run: python examples/solve_fig2.py
"""

from pathlib import Path

import mobile_ik as mi

problem, settings = mi.load_problem(Path(__file__).with_name("paper_fig2.toml"))
result = mi.verify(mi.solve(problem, settings))
print(result.status.value, result.iterations, f"{result.error:.3e}", f"{result.verified_error:.3e}")
t, q, y = mi.trajectory(result, 5)
for ti, qi, yi in zip(t, q, y):
    print(f"t = {ti:.2f}  platform {qi.round(3)}  tool {yi.round(3)}")
