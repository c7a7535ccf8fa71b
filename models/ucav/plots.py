"""The paper's figures from an extracted solution (matplotlib's object API, PNG files).

* `plot_trajectories`: 2-D and 3-D trajectories with threat hemispheres and
  targets (paper Figs 7 and 11);
* `plot_controls`: alpha_dot, beta_dot, mu_dot, delta (Figs 8 and 12);
* `plot_states`: v, gamma, psi, m, alpha, beta, mu and altitude (Figs 9 and 13);
* `plot_separation`: every pairwise distance with R_safe (Figs 10 and 14);
* `plot_all`: all four into a directory; `plot_all_in_background` draws them in
  a forked process while the caller goes on (the re-check), where the OS forks.

One colour per aircraft throughout (leader blue, followers cyan, then others);
radars are drawn dashed, SAMs solid; release events are stars / dotted lines.
Controls are drawn at their collocated points only (elsewhere they belong to no
interpolating polynomial).  Figures are `matplotlib.figure.Figure` objects, not
pyplot's: importing this module selects no backend and keeps no global state.
matplotlib itself is imported at the first figure (`new_figure`): a plan that is
drawn in the background (`plot_all_in_background`) imports it there, not on the
critical path (Pyomo's import hook no longer adds pyplot and pylab to it:
`pyomo_ucav.startup`).
"""

import multiprocessing
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

import numpy as np

from .formation import member_pairs
from .solution import mission
from .variables import bounds

AIRCRAFT_COLOURS = ("tab:blue", "tab:cyan", "tab:orange", "tab:green", "tab:purple", "tab:brown")
THREAT_COLOURS = {"radar": "tab:red", "sam": "tab:olive"}
Z_EXAGGERATION = 3.0  # vertical stretch of the 3-D view
PAIR_COLOURS = ("tab:red", "tab:purple", "tab:green", "tab:brown", "tab:pink", "tab:gray")  # red first (Fig 10)


def aircraft_colours(scenario):
    """Name -> colour, leader first (blue, as in the paper), then followers in file order."""
    names = sorted(scenario.vehicle_names, key=lambda n: scenario.vehicle(n).role != "leader")
    return {n: AIRCRAFT_COLOURS[k % len(AIRCRAFT_COLOURS)] for k, n in enumerate(names)}


#: samples of a state's polynomial per mesh interval in the figures (eq 26 between the nodes)
SAMPLES_PER_INTERVAL = 8


def series(solution, name, key, collocated_only=False):
    """Concatenated (t, values) of one vehicle over all phases.

    A state: its interpolating polynomial (eq 26, through `solution.mission`) sampled
    ``SAMPLES_PER_INTERVAL`` times per mesh interval and at each phase's end, so a release
    time appears twice (the values before and after it). ``collocated_only``: the values at
    the collocated points (a control: elsewhere it belongs to no interpolating polynomial).
    """
    if collocated_only:
        ts, vs = [], []
        for ph in solution["vehicles"][name]:
            mask = np.asarray(ph["collocated"], bool)
            ts.append(np.asarray(ph["t"], float)[mask])
            vs.append(np.asarray(ph[key], float)[mask])
        return np.concatenate(ts), np.concatenate(vs)
    ts, vs = [], []
    for ph in _mission(solution, name).phases:
        g = ph.trajectory.grid
        inner = [np.linspace(a, b, SAMPLES_PER_INTERVAL, endpoint=False) for a, b in zip(g.breaks[:-1], g.breaks[1:])]
        s = np.concatenate(inner + [g.breaks[-1:]])
        ts.append(ph.t0 + ph.duration * (s - g.lower) / (g.upper - g.lower))
        vs.append(ph.trajectory.evaluate(f"{key}[{name}]", s))
    return np.concatenate(ts), np.concatenate(vs)


_MISSIONS: dict = {}  # the last solution's missions, per vehicle (a figure reads several series)


def _mission(solution, name):
    cached = _MISSIONS.get("solution")
    if cached is not solution:
        _MISSIONS.clear()
        _MISSIONS["solution"] = solution
    if name not in _MISSIONS:
        _MISSIONS[name] = mission(solution, [name])
    return _MISSIONS[name]


def _release_lines(ax, solution, colours):
    for rel in solution["releases"]:
        ax.axvline(rel["time"], color=colours[rel["vehicle"]], ls=":", lw=1)


def hemisphere(ax, centre, radius, colour, linestyle="-"):
    """A threat zone's hemisphere as a wireframe on a 3-D axis."""
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 36), np.linspace(0, np.pi / 2, 10))
    x = centre[0] + radius * np.cos(u) * np.sin(v)
    y = centre[1] + radius * np.sin(u) * np.sin(v)
    z = radius * np.cos(v)
    ax.plot_wireframe(x, y, z, color=colour, lw=0.4, alpha=0.35, linestyle=linestyle)


def plot_trajectories(solution, scenario, path):
    """Figs 7/11: (a) top view with threat circles, (b) 3-D view with threat hemispheres."""
    colours = aircraft_colours(scenario)
    fig = new_figure(figsize=(14, 6.2))
    ax2 = fig.add_subplot(1, 2, 1)
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    seen = set()
    for t in scenario.threats:
        tt = scenario.threat_types[t.type]
        c, dashed = THREAT_COLOURS[tt.kind], tt.kind == "radar"
        label = t.type if t.type not in seen else None
        seen.add(t.type)
        ax2.add_patch(_circle(t.position_km, tt.zone_radius_km, fill=True, alpha=0.12, color=c))
        ax2.add_patch(
            _circle(
                t.position_km, tt.zone_radius_km, fill=False, color=c, ls="--" if dashed else "-", lw=1.2, label=label
            )
        )
        ax2.annotate(t.name, t.position_km, ha="center", va="center", fontsize=7, color=c)
        hemisphere(ax3, t.position_km, tt.zone_radius_km, c, "--" if dashed else "-")
    for tg in scenario.targets:
        for ax in (ax2,):
            ax.plot(*tg.position_km[:2], "k.", ms=10)
            ax.annotate(tg.name, tg.position_km[:2], xytext=(4, 4), textcoords="offset points", fontsize=8)
        ax3.scatter(*tg.position_km, color="k", s=20)
    for name in scenario.vehicle_names:
        _, x = series(solution, name, "x")
        _, y = series(solution, name, "y")
        _, z = series(solution, name, "z")
        c = colours[name]
        ax2.plot(x, y, color=c, lw=2, label=f"{name} ({scenario.vehicle(name).role})")
        ax2.plot(x[0], y[0], "o", color=c, ms=6)
        ax2.plot(x[-1], y[-1], "s", color=c, ms=6)
        ax3.plot(x, y, z, color=c, lw=2, label=name)
    for e, rel in enumerate(solution["releases"]):  # release e ends phase e
        ph = solution["vehicles"][rel["vehicle"]][e]
        ax2.plot(
            ph["x"][-1],
            ph["y"][-1],
            "*",
            color=colours[rel["vehicle"]],
            ms=13,
            mec="k",
            label=f"release {rel['vehicle']} ({rel['time']:.1f} s)",
        )
        ax3.scatter(ph["x"][-1], ph["y"][-1], ph["z"][-1], marker="*", s=120, color=colours[rel["vehicle"]])
    ax2.set(xlabel="x (North) [km]", ylabel="y (East) [km]", title="(a) 2-D trajectories and threat zones")
    ax2.set_aspect("equal")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=7, loc="lower right")
    lo, hi = np.array(ax3.get_xlim3d()), np.array(ax3.get_ylim3d())
    ax3.set_zlim3d(0, ax3.get_zlim3d()[1])
    ax3.set_box_aspect((np.ptp(lo), np.ptp(hi), Z_EXAGGERATION * ax3.get_zlim3d()[1]))
    ax3.set(
        xlabel="x [km]",
        ylabel="y [km]",
        zlabel="altitude z [km]",
        title=f"(b) 3-D trajectories (altitude x{Z_EXAGGERATION:g})",
    )
    ax3.view_init(elev=28, azim=-125)
    ax3.legend(fontsize=7)
    fig.suptitle(f"{scenario.title}: formation trajectories")
    return save_figure(fig, path)


def plot_controls(solution, scenario, path):
    """Figs 8/12: the control variables alpha_dot, beta_dot, mu_dot [deg/s] and delta."""
    colours = aircraft_colours(scenario)
    lim = bounds(scenario)
    panels = [
        ("alpha_dot", "(a) angle-of-attack rate [deg/s]", np.degrees),
        ("beta_dot", "(b) sideslip rate [deg/s]", np.degrees),
        ("mu_dot", "(c) bank rate [deg/s]", np.degrees),
        ("delta", "(d) throttle delta [-]", lambda a: a),
    ]
    fig = new_figure(figsize=(12, 7.5))
    axes = fig.subplots(2, 2, sharex=True)
    for ax, (key, title, conv) in zip(axes.flat, panels):
        for name in scenario.vehicle_names:
            t, u = series(solution, name, key, collocated_only=True)
            ax.plot(t, conv(u), ".-", color=colours[name], lw=1.3, ms=3, label=name)
        for b in lim[key]:
            if b is not None:
                ax.axhline(conv(np.array(b)), color="grey", ls="--", lw=0.8)
        _release_lines(ax, solution, colours)
        ax.set(title=title)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{scenario.title}: control variables (dashed: bounds, dotted: releases)")
    return save_figure(fig, path)


def plot_states(solution, scenario, path):
    """Figs 9/13: v [m/s], gamma, psi, alpha, beta, mu [deg], m [kg] and altitude [km]."""
    colours = aircraft_colours(scenario)
    panels = [
        ("v", "(a) airspeed v [m/s]", lambda a: 1e3 * a),
        ("gamma", "(b) flight-path angle gamma [deg]", np.degrees),
        ("psi", "(c) heading psi [deg]", np.degrees),
        ("m", "(d) mass m [kg]", lambda a: 1e3 * a),
        ("alpha", "(e) angle of attack alpha [deg]", np.degrees),
        ("beta", "(f) sideslip beta [deg]", np.degrees),
        ("mu", "(g) bank mu [deg]", np.degrees),
        ("z", "(h) altitude z [km]", lambda a: a),
    ]
    fig = new_figure(figsize=(17, 7.5))
    axes = fig.subplots(2, 4, sharex=True)
    for ax, (key, title, conv) in zip(axes.flat, panels):
        for name in scenario.vehicle_names:
            t, x = series(solution, name, key)
            ax.plot(t, conv(x), color=colours[name], lw=1.6, label=name)
        _release_lines(ax, solution, colours)
        ax.set(title=title)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{scenario.title}: state variables (dotted: releases)")
    return save_figure(fig, path)


def plot_separation(solution, scenario, path):
    """Figs 10/14: distance between every pair of members, with R_safe."""
    colours = aircraft_colours(scenario)  # release lines
    fig = new_figure(figsize=(8, 4.5))
    ax = fig.subplots()
    styles = ["-", "--", "-.", ":"]
    for k, (a, b) in enumerate(member_pairs(scenario.vehicle_names)):
        t, _ = series(solution, a, "x")
        d = np.sqrt(sum((series(solution, a, s)[1] - series(solution, b, s)[1]) ** 2 for s in "xyz"))
        ax.plot(t, d, styles[k % len(styles)], color=PAIR_COLOURS[k % len(PAIR_COLOURS)], lw=1.8, label=f"|{a} - {b}|")
    ax.axhline(
        scenario.formation.safe_distance_km,
        color="tab:blue",
        ls="--",
        label=f"R_safe = {scenario.formation.safe_distance_km} km",
    )
    _release_lines(ax, solution, colours)
    ax.set(xlabel="time [s]", ylabel="relative distance [km]", title=f"{scenario.title}: relative distance")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def plot_all(solution, scenario, out_dir, prefix=""):
    """Write the four figures (three for one aircraft) into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    figures = [
        plot_trajectories(solution, scenario, out / f"{prefix}trajectories.png"),
        plot_controls(solution, scenario, out / f"{prefix}controls.png"),
        plot_states(solution, scenario, out / f"{prefix}states.png"),
    ]
    if len(scenario.vehicles) > 1:  # one aircraft (an agent of a sequential plan) has no pair
        figures.append(plot_separation(solution, scenario, out / f"{prefix}separation.png"))
    return figures


def new_figure(**kw):
    from matplotlib.figure import Figure

    return Figure(**kw)


def _circle(*args, **kw):
    from matplotlib.patches import Circle

    return Circle(*args, **kw)


def plot_all_in_background(solution, scenario, out_dir, prefix=""):
    """`plot_all` in a forked child process; returns a Future of the paths.

    Drawing the four figures takes about as long as the re-check of a plan (3-4 s
    each on offline case 1, this 2-core machine), and neither needs the other: the
    figures are drawn on the other core. ``.result()`` waits and re-raises an error
    of the child. Where ``fork`` is not available the figures are drawn here and
    the Future is already done.
    """
    if "fork" not in multiprocessing.get_all_start_methods():
        done = Future()
        done.set_result(plot_all(solution, scenario, out_dir, prefix))
        return done
    pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork"))
    future = pool.submit(plot_all, solution, scenario, out_dir, prefix)
    pool.shutdown(wait=False)  # the worker exits once the figures are written
    return future


def save_figure(fig, path):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    return path
