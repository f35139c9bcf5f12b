"""Figures and the Markdown report of a run of episodes.

Three figures, each with axes in physical units and a legend:

* ``value.png`` — the final game's time to goal over the workspace, with the
  obstacles, the goal, the capture-basin boundary and every episode's path;
* ``disturbance.png`` — along the last episode's path, each disturbance
  component as estimated (with its 95 % pointwise confidence band) against the
  truth, and the set of the game in use there (its learned bounds, or ``±`` its
  bound);
* ``episodes.png`` — per episode, the bound in use against the true sup |d|, and
  the flown and guaranteed times to goal.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..plotting import _pyplot, plot_value

__all__ = ["bank_summary", "write_report"]


def bank_summary(details: list[dict[str, Any]]) -> str:
    """The bank in one line: each game's kind and bound, retired or falsified ones marked.

    Parameters
    ----------
    details : list of dict
        :attr:`AnytimeController.bank` (``kind``, ``bound``, ``retired``, ``falsified``).
        A learned set's bound is its largest ``|d|``: the prior's where the data do not
        reach.

    Returns
    -------
    str
    """
    def one(g: dict[str, Any]) -> str:
        marks = [m for m in ("retired", "falsified") if g.get(m)]
        return f"{g['kind']} {g['bound']:.3f}" + (f" ({', '.join(marks)})" if marks else "")

    return ", ".join(one(g) for g in details)


def _value_figure(controller: Any, runs: list[Any], path: Path) -> None:
    fig, ax = plot_value(controller.active_planner, trajectories=[r.states for r in runs])
    ax.set_title(f"Time to goal of the final game (bound {controller.active_bound:.3f}), "
                 f"{len(runs)} episodes")
    fig.savefig(path, dpi=120)
    _pyplot().close(fig)


def _disturbance_figure(controller: Any, scenario: Any, run: Any, path: Path) -> None:
    plt = _pyplot()
    pd = len(scenario.world.lower)
    pos = np.asarray(run.states)[:, :pd]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])
    truth = scenario.field(pos)
    est = controller.estimator
    q = truth.shape[1]
    fig, axes = plt.subplots(q, 1, figsize=(7.0, 2.6 * q + 0.6), sharex=True, layout="constrained")
    axes = np.atleast_1d(axes)
    names = ["x", "y", "z"]
    for j, ax in enumerate(axes):
        ax.plot(arc, truth[:, j], color="black", lw=1.6, label="true disturbance")
        if est is not None:
            mean = est.predict(pos)
            lo, hi = est.confidence_interval(pos, alpha=scenario.alpha)
            mean, lo, hi = (np.asarray(a).reshape(len(pos), -1)[:, j] for a in (mean, lo, hi))
            ax.plot(arc, mean, color="tab:blue", lw=1.4, label="LS-SVM estimate")
            ax.fill_between(arc, lo, hi, color="tab:blue", alpha=0.25,
                            label=f"{100 * (1 - scenario.alpha):.0f} % confidence band")
        game = controller.active_game
        if game.kind == "boxes":
            # A state-dependent set: its bounds where the path went, the prior's where uncovered.
            low, high = (np.asarray(a)[:, j] for a in game.set.bounds(pos))
            ax.plot(arc, high, color="tab:red", ls="--", lw=1.0, label="learned set in use")
            ax.plot(arc, low, color="tab:red", ls="--", lw=1.0)
        else:
            b = controller.active_bound
            ax.axhline(b, color="tab:red", ls="--", lw=1.0, label=f"bound in use ±{b:.3f}")
            ax.axhline(-b, color="tab:red", ls="--", lw=1.0)
        ax.set_ylabel(f"d_{names[j] if j < 3 else j} [m/s]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize="small", ncols=2)
    axes[-1].set_xlabel("distance along the last episode's path [m]")
    axes[0].set_title("Disturbance along the path: estimate and band against the truth")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _episodes_figure(summary: dict[str, Any], path: Path) -> None:
    plt = _pyplot()
    eps = summary["episodes"]
    k = [e["episode"] for e in eps]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.0, 5.6), sharex=True, layout="constrained")
    top.step(k, [e["disturbance_bound"] for e in eps], where="mid", color="tab:red", lw=1.8,
             marker="o", label="bound in use")
    top.axhline(summary["true_bound"], color="black", ls=":", label="true sup |d|")
    top.axhline(summary["conservative_bound"], color="0.5", ls="--", label="prior bound R")
    top.set_ylabel("disturbance bound [m/s]")
    top.set_ylim(bottom=0)
    top.legend(fontsize="small")
    top.grid(alpha=0.3)
    flown = [np.nan if e["time_to_goal"] is None else e["time_to_goal"] for e in eps]
    guaranteed = [np.nan if e["guaranteed_time"] is None else e["guaranteed_time"] for e in eps]
    bottom.plot(k, flown, "o-", color="tab:blue", label="flown (true disturbance)")
    bottom.plot(k, guaranteed, "s--", color="tab:orange", label="guaranteed (worst case)")
    bottom.set_ylabel("time to goal [s]")
    bottom.set_xlabel("episode")
    bottom.set_xticks(k)
    bottom.legend(fontsize="small")
    bottom.grid(alpha=0.3)
    top.set_title("Learning: the bound in use and the time to goal per episode")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_report(out: Path, scenario: Any, controller: Any, runs: list[Any],
                 summary: dict[str, Any]) -> list[str]:
    """Draws the figures and writes ``report.md`` into ``out``; returns the file names.

    Parameters
    ----------
    out : pathlib.Path
        An existing output folder.
    scenario : Scenario
        The scenario that was run.
    controller : AnytimeController
        The controller at the end of the run.
    runs : list of Rollout
        The episodes' runs, in order.
    summary : dict
        The contents of ``summary.json`` (see :func:`safeplan.app.episodes.run_scenario`).

    Returns
    -------
    list of str
        The names of the files written (``value.png``, ``disturbance.png``,
        ``episodes.png``, ``report.md``).
    """
    _value_figure(controller, runs, out / "value.png")
    _disturbance_figure(controller, scenario, runs[-1], out / "disturbance.png")
    _episodes_figure(summary, out / "episodes.png")
    eps = summary["episodes"]
    first, last = eps[0], eps[-1]
    lines = [
        "# safeplan: data-driven anytime control",
        "",
        f"Scenario `{scenario.source}`: prior bound R = {scenario.conservative_bound}, "
        f"true sup |d| = {summary['true_bound']:.3f}, {len(eps)} episodes, "
        f"seed {scenario.seed}; episodes and evaluation took {summary['seconds']:.1f} s.",
        "",
        "| episode | game | guarantee | bound in use | samples | flown time [s] "
        "| guaranteed time [s] | reached | collided | min clearance [m] | fallbacks |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in eps:
        def s(v: float | None) -> str:
            return "∞" if v is None else f"{v:.3f}"

        lines.append(f"| {e['episode']} | {e['game']} | {e['guarantee']} | "
                     f"{e['disturbance_bound']:.3f} | {e['samples']} | "
                     f"{s(e['time_to_goal'])} | {s(e['guaranteed_time'])} | {e['reached']} | "
                     f"{e['collided']} | {e['min_clearance']:.4f} | {e['fallbacks']} |")
    lines += ["", f"Bank at the end: {bank_summary(summary['bank_details'])}. "
              f"Collisions: {summary['collisions']}.", ""]
    if first["time_to_goal"] and last["time_to_goal"]:
        gain = 100 * (1 - last["time_to_goal"] / first["time_to_goal"])
        refined = summary.get("prior_refined_time_to_goal")
        split = ""
        if refined:
            split = (f" The prior game refined to {last['samples']} samples flies "
                     f"{refined:.3f} s: {100 * (1 - refined / first['time_to_goal']):.1f} points "
                     f"of the gain come from the finer plan, "
                     f"{100 * (refined - last['time_to_goal']) / first['time_to_goal']:.1f} from "
                     "learning: the last flight is "
                     f"{100 * (1 - last['time_to_goal'] / refined):.1f} % "
                     "faster than the prior game's at equal samples.")
        lines += [
            f"The last episode reached the goal {gain:.1f} % faster than the first. The first "
            f"was flown on a coarse plan ({first['samples']} samples) of the prior game, the "
            f"last on the game in use then, at {last['samples']} samples.{split} The time "
            f"guaranteed under the `{last['guarantee']}` guarantee went from "
            f"{first['guaranteed_time']:.3f} s to {last['guaranteed_time']:.3f} s"
            + (" (under `prior` it is the prior game's: learned inputs pass its safety "
               "filter, so the claim never rests on the learned sets)."
               if last["guarantee"] == "prior" else "."), "",
        ]
    mc = summary.get("monte_carlo") or {}
    if mc:
        f, t = mc["final"], mc["true_bound_game"]
        lines += [
            f"Monte Carlo from {f['runs']} random starts in the final capture basin: "
            f"{f['reached']} reached the goal, {f['collisions']} collided; mean time "
            f"{f['mean_time_to_goal'][0]:.3f} s (95 % CI {f['mean_time_to_goal'][1]:.3f}–"
            f"{f['mean_time_to_goal'][2]:.3f}) against {t['mean_time_to_goal'][0]:.3f} s for "
            f"a game planned with the true bound: ratio {mc['mean_time_ratio']:.3f} (that "
            f"game certifies {mc['true_bound_game_certified']} of the starts and is flown from "
            f"all of them).", "",
        ]
    lines += [
        "## Value function and paths", "", "![value](value.png)", "",
        "## Learned disturbance along the last path", "", "![disturbance](disturbance.png)", "",
        "## Bound and time per episode", "", "![episodes](episodes.png)", "",
    ]
    (out / "report.md").write_text("\n".join(lines))
    return ["value.png", "disturbance.png", "episodes.png", "report.md"]
