"""How the formation turns: coordinated flight (the default) against the paper's free sideslip.

    python examples/sideslip_turns.py [--out runs/sideslip]

Solves offline case 1 twice on the same fixed mesh (8 intervals x 4 LGR points
per phase): with ``airframe.sideslip = "coordinated"`` (beta = 0, every turn by
bank) and with ``"free"`` (the paper's beta state with the F-4 side force and
our sideslip drag).  Both plans are re-checked with the specified physics
(`models.ucav.recheck`).  The figure ``turns.png`` shows, for the leader, the
bank angle, the sideslip angle, the lateral load factor n_y = (Y - T cos(alpha)
sin(beta)) / (m g) and the turn rate, and the text prints the objectives and the
re-check's worst figures: a coordinated turn has n_y = 0 (the ball centred), the
free plan turns partly by skidding.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from models.ucav import load_scenario, run_scenario, specified  # noqa: E402
from models.ucav.variables import CONTROLS, STATES, si_scale  # noqa: E402


def leader_series(res):
    """Time, bank, sideslip [deg], n_y [g] and turn rate [deg/s] of the leader at the solution's points."""
    a = res.scenario.airframe
    out = {k: [] for k in ("t", "mu", "beta", "n_y", "psi_dot")}
    for ph in res.solution["vehicles"]["leader"]:
        mask = ph["collocated"]
        s = {k: ph[k][mask] * si_scale(k) for k in STATES}
        u = {c: ph[c][mask] * si_scale(c) for c in CONTROLS}
        r, f = specified.rates(s, u, a)
        n_y = (f["side"] - f["thrust"] * np.cos(s["alpha"]) * np.sin(s["beta"])) / (s["m"] * specified.STANDARD_GRAVITY)
        for k, v in (
            ("t", ph["t"][mask]),
            ("mu", np.degrees(s["mu"])),
            ("beta", np.degrees(s["beta"])),
            ("n_y", n_y),
            ("psi_dot", np.degrees(r["psi"])),
        ):
            out[k].append(v)
    return {k: np.concatenate(v) for k, v in out.items()}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=str(ROOT / "runs" / "sideslip"))
    args = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    base = load_scenario(ROOT / "models" / "scenarios" / "offline_case1.toml")
    runs = {}
    for mode in ("coordinated", "free"):
        scn = base.model_copy(update={"airframe": base.airframe.model_copy(update={"sideslip": mode})})
        print(f"solving offline case 1 with sideslip = {mode!r} (8 x 4 per phase) ...", flush=True)
        res = run_scenario(scn, intervals=8, degree=4)
        if not res.summary.optimal:
            print(f"  {mode}: solve failed ({res.summary.termination}); nothing plotted")
            return 1
        w = res.check.worst()
        print(
            f"  J = {res.solution['objective']['J']:.6f}, t_f = {res.solution['objective']['terms']['time']:.2f} s, "
            f"re-check position error {w['position_error_m']:.2f} m, violations: {res.check.violations() or 'none'}"
        )
        print(f"  model terms: { {k: v for k, v in res.check.model_terms.items() if k != 'added'} }")
        runs[mode] = leader_series(res)
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    for ax, (key, label) in zip(
        axes.flat,
        (
            ("mu", "bank mu [deg]"),
            ("beta", "sideslip beta [deg]"),
            ("n_y", "lateral load factor n_y [g]"),
            ("psi_dot", "turn rate psi_dot [deg/s]"),
        ),
    ):
        for mode, style in (("coordinated", "-"), ("free", "--")):
            ax.plot(runs[mode]["t"], runs[mode][key], style, label=mode)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend()
    fig.suptitle("Offline case 1, leader: coordinated turns (default) against free sideslip")
    fig.tight_layout()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "turns.png", dpi=130)
    print(f"wrote {out / 'turns.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
