"""Reproduce the paper's run (Figs. 2–5): Table 1 arm, K_p = 40, K_d = 12.6, 10 s at 1 ms.

Writes two runs and prints how they compare with the paper:

- ``--out`` (default ``results/``, the folder ``ctc simulate`` writes by default): continuous
  control (the ideal of eq. 5) — figures, record, config, summary and the meshcat animation;
- ``--sampled-out`` (default ``results_sampled_1ms/``): the same with a 1 ms zero-order-hold
  controller, whose ~1e-3 rad errors look like the paper's Fig. 4 (errata item 5).

Usage: ``python scripts/reproduce_paper.py [--out results] [--sampled-out results_sampled_1ms]
[--duration 10] [--no-html]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ctc.runs.run import build_run
from ctc.runs.saved import write_run
from ctc.spec.run_spec import RunSpec

#: What the paper's figures show (PAPER.md Sec. 3), for the comparison table.
PAPER_FIGURES = {
    "q range [rad]": "q1 0…1.5, q2 0…2",
    "max |e| [rad]": "~4e-3 (Fig. 4, x1e-3 axis)",
    "max |tau| [N m]": "~10 (Fig. 5)",
}


def reproduce(out: Path, sampled_out: Path, duration: float = 10.0, html: bool = True) -> dict[str, dict]:
    """Run the continuous and the 1 ms sampled paper runs; return their summaries by run name."""
    summaries = {}
    for name, period, target in (("paper", None, out), ("paper_sampled_1ms", 1e-3, sampled_out)):
        spec = RunSpec().with_values({"simulation.duration": duration, "simulation.control_period": period})
        run = build_run(spec)
        result = run.simulate()
        animation = Path(target) / "animation.html" if html and period is None else None
        written = write_run(target, run, result, html=animation)  # as a whole, replacing a previous run there
        summaries[name] = {
            "q_min": result.q.min(axis=0).round(3).tolist(),
            "q_max": result.q.max(axis=0).round(3).tolist(),
            "max_abs_error_rad": result.max_abs_error().tolist(),
            "max_abs_torque_nm": result.max_abs_torque().tolist(),
            "folder": str(written.folder),
        }
    return summaries


def main(argv: list[str] | None = None) -> int:
    """Run and print the comparison; return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "results", help="the paper run's folder (default results/)")
    parser.add_argument(
        "--sampled-out",
        type=Path,
        default=ROOT / "results_sampled_1ms",
        help="the 1 ms sampled run's folder (default results_sampled_1ms/)",
    )
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time [s] (default 10, the paper's)")
    parser.add_argument("--no-html", action="store_true", help="skip the meshcat animation")
    args = parser.parse_args(argv)
    summaries = reproduce(args.out, args.sampled_out, args.duration, html=not args.no_html)
    print(f"{'run':<20} {'q1 range':>14} {'q2 range':>14} {'max |e1|,|e2| [rad]':>24} {'max |tau| [N m]':>16}")
    for name, s in summaries.items():
        e = ", ".join(f"{x:.1e}" for x in s["max_abs_error_rad"])
        tau = ", ".join(f"{x:.2f}" for x in s["max_abs_torque_nm"])
        print(
            f"{name:<20} {s['q_min'][0]:>6.2f}…{s['q_max'][0]:<6.2f} {s['q_min'][1]:>6.2f}…{s['q_max'][1]:<6.2f} "
            f"{e:>24} {tau:>16}"
        )
    print("paper (Figs. 2–5): " + "; ".join(f"{k} {v}" for k, v in PAPER_FIGURES.items()))
    for s in summaries.values():
        print(f"wrote {s['folder']}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
