"""The online figures (paper Figs 17-24).

Part of `models.ucav.online` (the package doc describes the method).
"""

from __future__ import annotations

import logging
import math

import numpy as np


from .. import formation
from ..plots import hemisphere, save_figure
from .trajectories import mission_end_time, plan_releases

logger = logging.getLogger("pyomo_ucav")


# ============================================================================== figures
LEADER_OFF, FOLLOWER_OFF = "tab:blue", "tab:cyan"  # paper Figs 17-24: offline blue / cyan
LEADER_ON, FOLLOWER_ON = "red", "magenta"  # replanned: red / magenta


def _colours(base):
    names = sorted(base.vehicle_names, key=lambda n: base.vehicle(n).role != "leader")
    off = [LEADER_OFF, FOLLOWER_OFF, "tab:green", "tab:olive"]
    on = [LEADER_ON, FOLLOWER_ON, "darkorange", "purple"]
    return ({n: off[k % 4] for k, n in enumerate(names)}, {n: on[k % 4] for k, n in enumerate(names)})


def _replanned_mask(plan, t):
    return np.array([plan.label_at(x).startswith("replan") for x in t])


def plot_online(out, out_dir):
    """Figures like the paper's Figs 17-20 (case 1) / 21-24 (case 2); returns their paths."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    planner, base = out.planner, out.base
    plan = planner.plan
    offline = plan.segments[0][2]  # the offline plan, held past its end
    t_end = max(mission_end_time(plan), planner.offline.t1)
    t = np.append(np.arange(plan.start, t_end, 0.1), t_end)
    ex, off = plan(t), offline(t)
    t_off = t <= planner.offline.t1
    off = {k: np.where(t_off, x, np.nan) for k, x in off.items()}
    rep = _replanned_mask(plan, t)
    c_off, c_on = _colours(base)
    sit = planner.situation_at(math.inf)
    title = out.spec.title
    paths = []

    # -- Fig 17 / 21: trajectories (2-D, zoom with every window's plan, 3-D)
    fig = Figure(figsize=(19, 6.4))
    ax2, axz = fig.add_subplot(1, 3, 1), fig.add_subplot(1, 3, 2)
    ax3 = fig.add_subplot(1, 3, 3, projection="3d")
    for th in sit.threats:
        tt = base.threat_types[th.type]
        col = "tab:red" if tt.kind == "radar" else "tab:olive"
        new = th.detected_s is not None
        for ax in (ax2, axz):
            ax.add_patch(Circle(th.position_km, th.zone_radius_km, fill=True, alpha=0.10, color=col))
            ax.add_patch(
                Circle(
                    th.position_km,
                    th.zone_radius_km,
                    fill=False,
                    color=col,
                    ls=":" if new else ("--" if tt.kind == "radar" else "-"),
                    lw=1.6 if new else 1.0,
                )
            )
            if new:
                ax.add_patch(Circle(th.position_km, th.clearance_km, fill=False, color="k", ls=":", lw=0.8))
            ax.annotate(
                th.name + (f" (new, {th.detected_s:g} s)" if new else ""),
                th.position_km,
                ha="center",
                va="center",
                fontsize=7,
                color=col,
            )
        hemisphere(ax3, th.position_km, th.zone_radius_km, col, ":" if new else "-")
    old_targets = {tg.name: tg.position_km for tg in base.targets}
    for ax in (ax2, axz):
        for n, p in sit.targets.items():
            ax.plot(p[0], p[1], "k.", ms=10)
            ax.annotate(n, p[:2], xytext=(4, 4), textcoords="offset points", fontsize=8)
            if n in old_targets and tuple(old_targets[n]) != tuple(p):
                q = old_targets[n]
                ax.plot(q[0], q[1], "x", color="grey", ms=7)
                ax.annotate("", p[:2], q[:2], arrowprops={"arrowstyle": "->", "color": "grey"})
    for v in planner.vehicles:
        for ax in (ax2, axz):
            ax.plot(off[f"{v}.x"], off[f"{v}.y"], color=c_off[v], lw=1.6, label=f"{v} offline")
            xe, ye = np.where(rep, ex[f"{v}.x"], np.nan), np.where(rep, ex[f"{v}.y"], np.nan)
            ax.plot(xe, ye, color=c_on[v], lw=2.2, label=f"{v} replanned (executed)")
        ax3.plot(off[f"{v}.x"], off[f"{v}.y"], off[f"{v}.z"], color=c_off[v], lw=1.4)
        ax3.plot(
            np.where(rep, ex[f"{v}.x"], np.nan),
            np.where(rep, ex[f"{v}.y"], np.nan),
            np.where(rep, ex[f"{v}.z"], np.nan),
            color=c_on[v],
            lw=2.2,
        )
    for w in planner.windows:  # every window's whole plan (dotted), in the zoom
        if "solution" not in w:
            continue
        for v in planner.vehicles:
            xs = np.concatenate([ph["x"] for ph in w["solution"]["vehicles"][v]])
            ys = np.concatenate([ph["y"] for ph in w["solution"]["vehicles"][v]])
            axz.plot(xs, ys, ":", color=c_on[v], lw=0.9)
            axz.plot(xs[0], ys[0], "|", color="k", ms=8)
    for r in plan_releases(plan):
        v = r["vehicle"]
        p = plan(np.array([r["time"] - 1e-9]))
        for ax in (ax2, axz):
            ax.plot(
                p[f"{v}.x"][0],
                p[f"{v}.y"][0],
                "*",
                color=c_on[v] if r["segment"].startswith("replan") else c_off[v],
                ms=13,
                mec="k",
                label=f"release {v} -> {r['target']} ({r['time']:.1f} s)",
            )
    for ax in (ax2, axz):
        ax.set(xlabel="x (North) [km]", ylabel="y (East) [km]")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    ax2.set_title("(a) 2-D: offline and executed replanned trajectories")
    ax2.legend(fontsize=6.5, loc="lower right")
    if rep.any():
        sel = rep
        xs = np.concatenate([ex[f"{v}.x"][sel] for v in planner.vehicles])
        ys = np.concatenate([ex[f"{v}.y"][sel] for v in planner.vehicles])
        pad = 3.0
        axz.set_xlim(xs.min() - pad, xs.max() + pad)
        axz.set_ylim(ys.min() - pad, ys.max() + pad)
    axz.set_title("(b) replanning region: windows' plans (dotted, | = window start)")
    lo, hi = np.array(ax3.get_xlim3d()), np.array(ax3.get_ylim3d())
    ax3.set_zlim3d(0, ax3.get_zlim3d()[1])
    ax3.set_box_aspect((np.ptp(lo), np.ptp(hi), 3.0 * ax3.get_zlim3d()[1]))
    ax3.set(xlabel="x [km]", ylabel="y [km]", zlabel="z [km]", title="(c) 3-D (altitude x3)")
    ax3.view_init(elev=28, azim=-125)
    fig.suptitle(f"{title}: replanned trajectories (cf. paper Fig 17 / 21)")
    paths.append(save_figure(fig, out_dir / "online_trajectories.png"))

    # -- Figs 18 / 22 and 19 / 23: controls and states
    spans = [(g["t_start"], g["t_end"]) for g in planner.regions]
    panels_u = [
        ("alpha_dot", "(a) alpha rate [deg/s]", np.degrees),
        ("beta_dot", "(b) beta rate [deg/s]", np.degrees),
        ("mu_dot", "(c) mu rate [deg/s]", np.degrees),
        ("delta", "(d) throttle [-]", lambda a: a),
    ]
    panels_x = [
        ("v", "(a) v [m/s]", lambda a: 1e3 * a),
        ("gamma", "(b) gamma [deg]", np.degrees),
        ("psi", "(c) psi [deg]", np.degrees),
        ("m", "(d) m [kg]", lambda a: 1e3 * a),
        ("alpha", "(e) alpha [deg]", np.degrees),
        ("beta", "(f) beta [deg]", np.degrees),
        ("mu", "(g) mu [deg]", np.degrees),
        ("z", "(h) z [km]", lambda a: a),
    ]
    for name, panels, shape, fname in (
        ("controls", panels_u, (2, 2), "online_controls.png"),
        ("states", panels_x, (2, 4), "online_states.png"),
    ):
        fig = Figure(figsize=(max(14, 5 * shape[1]), 3.8 * shape[0]))
        axes = fig.subplots(*shape, sharex=True)
        for ax, (key, ttl, conv) in zip(np.atleast_1d(axes).flat, panels):
            for v in planner.vehicles:
                ax.plot(t, conv(off[f"{v}.{key}"]), color=c_off[v], lw=1.2, label=f"{v} offline")
                ax.plot(t, conv(np.where(rep, ex[f"{v}.{key}"], np.nan)), color=c_on[v], lw=1.6, label=f"{v} replanned")
            for a, b in spans:
                ax.axvspan(a, b, color="grey", alpha=0.1)
            ax.set(title=ttl)
            ax.grid(alpha=0.3)
        np.atleast_1d(axes).flat[0].legend(fontsize=7)
        fig.suptitle(
            f"{title}\n{name} (grey: replanning region; cf. paper Fig {18 if name == 'controls' else 19}"
            f" / {22 if name == 'controls' else 23})"
        )
        paths.append(save_figure(fig, out_dir / fname))

    # -- Fig 20 / 24: relative distance with R_safe
    fig = Figure(figsize=(9, 4.6))
    ax = fig.subplots()
    for a, b in formation.member_pairs(planner.vehicles):
        d_off = np.sqrt(sum((off[f"{a}.{k}"] - off[f"{b}.{k}"]) ** 2 for k in "xyz"))
        d_ex = np.sqrt(sum((ex[f"{a}.{k}"] - ex[f"{b}.{k}"]) ** 2 for k in "xyz"))
        ax.plot(t, d_off, color="tab:blue", lw=1.4, label=f"|{a} - {b}| offline")
        ax.plot(t, np.where(rep, d_ex, np.nan), color="red", lw=2.0, label=f"|{a} - {b}| replanned (executed)")
    ax.axhline(
        base.formation.safe_distance_km,
        color="tab:blue",
        ls="--",
        label=f"R_safe = {base.formation.safe_distance_km} km",
    )
    for a, b in spans:
        ax.axvspan(a, b, color="grey", alpha=0.1)
    ax.set(
        xlabel="time [s]", ylabel="relative distance [km]", title=f"{title}: relative distance (cf. paper Fig 20 / 24)"
    )
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    paths.append(save_figure(fig, out_dir / "online_separation.png"))
    return paths
