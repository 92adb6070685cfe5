"""``ccgame plot br|trajectories|landscape GAME --out FILE`` and ``ccgame plot surface SWEEP.csv --out FILE``.

Each figure is its own subcommand with only the options that apply to it.  Each is computed once
(the best-response curves with the certified equilibria they cross at, the cost landscape, one
simulated path, the sweep read back), printed (its ``format()``, or with ``--json`` its ``to_dict()``
and ``out``, the file written), and that same result drawn and saved.
"""

from __future__ import annotations

import argparse

from model.errors import OptionError

from ..names import DEFAULT_CURVE_POINTS, SURFACE_STYLES
from .common import (
    EXIT_NO_ANSWER,
    EXIT_OK,
    Parser,
    choice_arg,
    int_arg,
    load_game_for,
    no_answer,
    nonnegative_int_arg,
    positive_float_arg,
    print_json,
    prob_arg,
)

__all__ = ["FIGURES", "add_parser", "run"]

#: The figures, in the order of ``ccgame plot --help``.
FIGURES = ("br", "trajectories", "landscape", "surface", "tradeoff")
#: Fine steps per scheduling step of the trajectory figure's path.
TRAJECTORY_SUBSTEPS = 4
#: Seconds of the trajectory figure's path.
TRAJECTORY_HORIZON = 500.0
#: Grid points per axis of the cost landscape.
LANDSCAPE_POINTS = 101


def _common(p: argparse.ArgumentParser, what: str, keys: str) -> None:
    p.add_argument("game", help=what)
    p.add_argument(
        "--out", required=True, metavar="FILE", help="image file to write (format from the suffix)"
    )
    p.add_argument(
        "--json",
        action="store_true",
        help=f"machine-readable output: the computed result ({keys}) and out, the file written",
    )
    p.set_defaults(run=run)


def add_parser(sub) -> None:
    pl = sub.add_parser(
        "plot",
        help="the paper's figures: best-response curves, trajectories, cost landscapes, "
        "equilibrium surfaces of a sweep",
    )
    figures = pl.add_subparsers(dest="figure", required=True, metavar="FIGURE", parser_class=Parser)
    br = figures.add_parser("br", help="both best-response curves, the certified equilibria where they cross")
    _common(br, "game TOML file", "player1, player2, equilibria, edge")
    br.add_argument(
        "--points",
        type=int_arg("--points", 5),
        default=DEFAULT_CURVE_POINTS,
        help=f"opponent values of each curve (default {DEFAULT_CURVE_POINTS})",
    )
    tr = figures.add_parser(
        "trajectories", help="one simulated path: state, estimates, errors, transmissions"
    )
    _common(tr, "game TOML file", "the keys of ccgame simulate --json")
    tr.add_argument(
        "--p",
        type=prob_arg("--p"),
        default=None,
        help="player 1's probability of NOT transmitting (default: the certified equilibrium)",
    )
    tr.add_argument("--q", type=prob_arg("--q"), default=None, help="player 2's, likewise")
    tr.add_argument(
        "--horizon",
        type=positive_float_arg("--horizon"),
        default=TRAJECTORY_HORIZON,
        help=f"seconds (default {TRAJECTORY_HORIZON:g})",
    )
    tr.add_argument("--seed", type=nonnegative_int_arg("--seed"), default=0, help="seed (default 0)")
    tr.add_argument(
        "--quiet", action="store_true", help="no progress bar (it is shown only on a terminal anyway)"
    )
    la = figures.add_parser(
        "landscape", help="J1 and J2 over the box, the edge of D, the certified equilibria"
    )
    _common(la, "game TOML file", "p, q, J1, J2, rho, admissible, equilibria")
    la.add_argument(
        "--points",
        type=int_arg("--points", 5),
        default=LANDSCAPE_POINTS,
        help=f"grid points per axis (default {LANDSCAPE_POINTS})",
    )
    to = figures.add_parser(
        "tradeoff", help="each player's estimation part against its rate, Bernoulli and periodic classes"
    )
    _common(
        to, "game TOML file", "players (their curves, best policies, preferred class, equilibria), bernoulli"
    )
    to.add_argument(
        "--points",
        type=int_arg("--points", 5),
        default=LANDSCAPE_POINTS,
        help=f"probabilities of each Bernoulli curve (default {LANDSCAPE_POINTS})",
    )
    to.add_argument(
        "--max-period",
        type=int_arg("--max-period", 1),
        default=None,
        help="each player's longest period (default: 4 expected intervals at the Bernoulli equilibrium, cut to what a few seconds enumerate)",
    )
    su = figures.add_parser("surface", help="p* and q* over the swept parameters of a sweep")
    _common(su, "the CSV a ccgame sweep wrote", "names, axes, p, q, n_equilibria")
    su.add_argument(
        "--style",
        type=choice_arg("--style", SURFACE_STYLES),
        default=SURFACE_STYLES[0],
        help=f"one of {', '.join(SURFACE_STYLES)} (default {SURFACE_STYLES[0]})",
    )


def run(args: argparse.Namespace) -> int:
    from ..output import check_output_path
    from ..plot import save_figure

    check_output_path(args.out, "plot file", plot=True)
    out = _FIGURES[args.figure](args)
    if out is None:
        return EXIT_NO_ANSWER
    result, fig, text = out
    path = save_figure(fig, args.out)
    if args.json:
        print_json({**result.to_dict(), "out": str(path)})
    else:
        print(text)
        print(f"{args.figure} of {args.game} written to {path}")
    return EXIT_OK


def _br(args: argparse.Namespace):

    from ..best_response import best_response_curves
    from ..equilibrium import solve
    from ..plot import plot_best_responses

    game = load_game_for(
        f"plot {args.figure}",
        args.game,
        share=args.points / DEFAULT_CURVE_POINTS,
        advice="--points draws fewer opponent values",
    )
    curves = best_response_curves(game, args.points, equilibria=solve(game).equilibria)
    return curves, plot_best_responses(curves), curves.format(args.game)


def _landscape(args: argparse.Namespace):

    from ..analysis import cost_landscape
    from ..plot import plot_landscape

    game = load_game_for(
        f"plot {args.figure}",
        args.game,
        share=(args.points / LANDSCAPE_POINTS) ** 2,
        advice="--points takes a coarser grid",
    )
    land = cost_landscape(game, args.points)
    return land, plot_landscape(land), land.format(args.game)


def _trajectories(args: argparse.Namespace):
    """One path over the horizon from t = 0 (no burn-in), thinned to what the figure can show.

    Without ``--p``/``--q`` it is drawn at the certified equilibrium; a game without one gets
    ``None`` (the caller exits 1) after the reason is printed.
    """
    from model import simulate

    from ..equilibrium import solve
    from ..plot import plot_trajectories, trajectory_thin

    if (args.p is None) != (args.q is None):
        raise OptionError("--p and --q go together: give both, or neither for the certified equilibrium")
    from model.budget import COMMAND_STAGES

    # The measured whole run draws the default horizon; the Monte Carlo stage prices the horizon asked.
    stages = (
        COMMAND_STAGES["simulate"] + ("certified_solve",) * (args.p is None) + ("command:plot trajectories",)
    )

    def units(game) -> dict[str, float]:
        from model.simulate import scheduling_steps

        return {"simulate": TRAJECTORY_SUBSTEPS * scheduling_steps(args.horizon, game.h)}

    game = load_game_for(
        f"plot {args.figure}", args.game, units, stages, advice="a shorter --horizon draws less"
    )
    p, q = args.p, args.q
    if p is None:
        res = solve(game)
        eqs = [e for e in res.equilibria if e.certified]
        if not eqs:
            no_answer(args, f"nothing to draw at: {res.message}; give --p and --q")
            return None
        p, q = eqs[0].p, eqs[0].q
    r = simulate(
        game,
        p,
        q,
        horizon=args.horizon,
        paths=1,
        substeps=TRAJECTORY_SUBSTEPS,
        seed=args.seed,
        keep_trajectories=True,
        thin=trajectory_thin(args.horizon, game.h, TRAJECTORY_SUBSTEPS),
        burn_in=0.0,
        progress=False if args.quiet else None,
    )
    return r, plot_trajectories(r), f"game: {args.game}\n{r.format()}"


def _surface(args: argparse.Namespace):
    from ..plot import plot_surface
    from ..sweeps import read_surface

    result = read_surface(args.game)
    return result, plot_surface(result, style=args.style), result.format()


def _tradeoff(args: argparse.Namespace):

    from ..equilibrium import solve
    from ..plot import plot_tradeoff
    from ..schedules import tradeoff

    game = load_game_for(f"plot {args.figure}", args.game)
    res = solve(game)  # the built graphs are cached: tradeoff's own solve of it costs milliseconds
    if not any(e.certified for e in res.equilibria):
        no_answer(args, f"nothing to hold the other player at: {res.message}")
        return None
    result = tradeoff(game, args.points, args.max_period)
    return result, plot_tradeoff(result), result.format(args.game)


_FIGURES = {
    "br": _br,
    "trajectories": _trajectories,
    "landscape": _landscape,
    "surface": _surface,
    "tradeoff": _tradeoff,
}
