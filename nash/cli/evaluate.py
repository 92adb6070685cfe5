"""``ccgame eval GAME --p P --q Q``: both costs, ρ and Σ∞ at one point; or at a pair of scheduling policies.

With a periodic player (``--policy periodic --period1 K1 --period2 K2``, or per player
``--policy1/--policy2``) the pair's exact periodic costs are evaluated (:mod:`model.periodic`).
With a threshold player (``--policy threshold --delta1 D1 --delta2 D2``) the costs are exact where
a route exists and simulated otherwise (:meth:`model.CostModel.estimate_policies`); the answer says
which.
"""

from __future__ import annotations

import argparse
import math
import sys

from model.budget import ENV_TIME_LIMIT
from model.errors import OptionError
from model.names import ESTIMATE_METHODS, MONTE_CARLO_PATHS, MONTE_CARLO_STEPS, POLICY_CLASSES

from .common import (
    EXIT_NO_ANSWER,
    EXIT_OK,
    add_backend_args,
    add_policy_args,
    backend_choice,
    choice_arg,
    load_game_for,
    no_answer,
    nonnegative_int_arg,
    policy_classes,
    policy_pair,
    positive_int_arg,
    print_json,
)

__all__ = ["add_parser", "run"]

_JSON_KEYS = (
    "p",
    "q",
    "policy1",
    "policy2",
    "rate1",
    "rate2",
    "J1",
    "J2",
    "rho",
    "rho_converged",
    "rho_upper",
    "admissible",
    "Sigma",
    "truncation_bound",
    "sigma",
    "truncation",
)


def add_parser(sub) -> None:
    e = sub.add_parser(
        "eval", help="evaluate J1, J2 and Sigma_inf at (p, q), or at a pair of scheduling policies"
    )
    e.add_argument("game", help="game TOML file")
    add_policy_args(e, "required", POLICY_CLASSES)
    add_backend_args(
        e, default=None, shown="auto; a pair with a periodic player is solved exactly, not by a backend"
    )
    e.add_argument(
        "--paths",
        type=positive_int_arg("--paths"),
        default=None,
        help=f"a threshold pair's Monte Carlo paths (default {MONTE_CARLO_PATHS})",
    )
    e.add_argument(
        "--steps",
        type=positive_int_arg("--steps"),
        default=None,
        help=f"a threshold pair's measured steps per path (default {MONTE_CARLO_STEPS})",
    )
    e.add_argument(
        "--burn-in",
        type=nonnegative_int_arg("--burn-in"),
        default=None,
        help="a threshold pair's steps discarded at the start of each path (default steps/10)",
    )
    e.add_argument(
        "--seed",
        type=nonnegative_int_arg("--seed"),
        default=None,
        help="a threshold pair's seed (default: drawn)",
    )
    where = e.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=nonnegative_int_arg("--workers"),
        default=None,
        help="a threshold pair's Monte Carlo on this many local processes, by blocks of paths (default: in this "
        "process; the numbers do not depend on where the blocks run)",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDR",
        default=None,
        help="a threshold pair's Monte Carlo on a Dask scheduler, e.g. tcp://host:8786",
    )
    e.add_argument(
        "--estimator",
        type=choice_arg("--estimator", ESTIMATE_METHODS),
        default=None,
        help="a threshold pair: auto (exact where a route exists, else Monte Carlo), exact, or montecarlo",
    )
    e.add_argument("--json", action="store_true", help="machine-readable output")
    e.set_defaults(run=run)


#: Below this distance ``1 − ρ`` to the edge of the admissible set, ``eval`` says how many
#: digits the values keep: Σ∞ grows like ``1/(1 − ρ)`` and the linear solve loses about
#: ``log10 1/(1 − ρ)`` of the 16 digits; the count printed is that estimate, which errs on
#: the safe side (it understates the digits kept).
NEAR_EDGE = 1e-6


def _edge_note(rho: float) -> tuple[str | None, int]:
    """A note on the digits kept near the edge of D (``None`` away from it), and their number."""
    gap = 1.0 - rho
    if not (0.0 < gap < NEAR_EDGE):
        return None, 16
    digits = max(0, math.floor(-math.log10(sys.float_info.epsilon) - math.log10(1.0 / gap)))
    kept = (
        f"keep only about {digits} correct significant digit{'' if digits == 1 else 's'}"
        if digits
        else "are rounding noise: no digit can be trusted, so none is reported"
    )
    return (
        f"near the edge of the admissible set (1 - rho = {gap:.2g}): Sigma_inf grows like 1/(1 - rho) "
        f"and the values {kept}"
    ), digits


#: The share of the time limit ρ may take (a long chain of nearly equal unstable agents can need
#: minutes); past it ``eval`` prints a proved bound on ρ instead (:meth:`model.CostModel.evaluate`).
RHO_SHARE = 0.5


def _rho_seconds() -> float | None:
    from model.budget import time_limit

    limit = time_limit()
    return limit * RHO_SHARE if math.isfinite(limit) else None


def run(args: argparse.Namespace) -> int:
    from model import cost_model

    pol1, pol2 = policy_pair(args)
    classes = policy_classes(args)
    if "threshold" in classes:
        return _run_threshold(args, pol1, pol2)
    given = [f for f, v in _monte_carlo_flags(args) if v is not None]
    if given:
        raise OptionError(
            f"{', '.join(given)} {'applies' if len(given) == 1 else 'apply'} only to a pair with a threshold "
            "player (--policy threshold or --policy1/--policy2 threshold): the other pairs are evaluated exactly"
        )
    if "periodic" in classes:
        return _run_policies(args, pol1, pol2)
    args.p, args.q = pol1.p, pol2.p
    sigma, truncation = backend_choice(args)
    game = load_game_for("eval", args.game)
    cm = cost_model(game, sigma, truncation)
    ev = cm.evaluate(args.p, args.q, rho_seconds=_rho_seconds())
    status = EXIT_OK if ev.admissible else EXIT_NO_ANSWER
    note, digits = (
        _edge_note(ev.rho if ev.rho_upper is None else ev.rho_upper) if ev.admissible else (None, 16)
    )
    if args.json:
        d = {k: ev.to_dict()[k] for k in _JSON_KEYS}
        if note is not None:
            d["accuracy_note"] = note
        if digits == 0:  # a valid point whose values cannot be computed in double precision
            status = EXIT_NO_ANSWER
            d.update(J1=None, J2=None, Sigma=None)
        print_json({**d, "J_tilde_star": cm.error_model.J_tilde_star})
        return status
    print(f"game: {args.game}   Sigma backend: {cm.backend.label()}")
    if digits == 0:
        first = ev.format().splitlines()[0]
        print(
            first if ev.rho_upper is not None else f"p = {ev.p:g}, q = {ev.q:g}   rho(p, q) = {ev.rho:.17g}"
        )
        print(f"NO ANSWER: {note}")
        return EXIT_NO_ANSWER
    print(ev.format(cm.error_model.J_tilde_star))
    if note is not None:
        print(f"note: {note}")
    if ev.rho_upper is not None:
        print(
            f"note: rho did not converge within {_rho_seconds():g} s ({RHO_SHARE:g} of the time limit); "
            f"{ENV_TIME_LIMIT}=0 lets it take what it needs"
            + ("" if ev.rho_upper < 1.0 else "; without rho the digits the values keep are not estimated")
        )
    return status


def _run_policies(args: argparse.Namespace, pol1, pol2) -> int:
    """A pair with a periodic player: its exact periodic costs."""
    from model import cost_model

    if args.sigma is not None or args.truncation is not None:
        raise OptionError(
            "--sigma and --truncation choose how Sigma_inf of a Bernoulli pair enters the cost graphs; a pair "
            "with a periodic player is evaluated exactly (its period's Stein equation), so they do not apply"
        )
    game = load_game_for("eval", args.game)
    ev = cost_model(game).evaluate_policies(pol1, pol2)
    status = EXIT_OK if ev.admissible else EXIT_NO_ANSWER
    if args.json:
        print_json({**ev.to_dict(), "J_tilde_star": cost_model(game).error_model.J_tilde_star})
        return status
    print(f"game: {args.game}   exact periodic evaluation ({ev.method})")
    print(ev.format())
    return status


def _monte_carlo_flags(args: argparse.Namespace) -> list[tuple[str, object]]:
    return [
        ("--paths", args.paths),
        ("--steps", args.steps),
        ("--burn-in", args.burn_in),
        ("--seed", args.seed),
        ("--estimator", args.estimator),
        ("--workers", args.workers),
        ("--scheduler", args.scheduler),
    ]


def _run_threshold(args: argparse.Namespace, pol1, pol2) -> int:
    """A pair with a threshold player: exact where a route exists, else Monte Carlo; a divergent pair has no answer."""
    from model import cost_model
    from model.errors import InadmissibleError
    from model.policies import Threshold

    if args.sigma is not None or args.truncation is not None:
        raise OptionError(
            "--sigma and --truncation choose how Sigma_inf of a Bernoulli pair enters the cost graphs; a pair "
            "with a threshold player is evaluated exactly or simulated on the error model, so they do not apply"
        )
    # The measured run simulates the defaults; the Monte Carlo's work is paths x steps (burn-in included).
    # --workers is not credited: the measured run's one block already runs on this machine's CPUs.
    paths = args.paths if args.paths is not None else MONTE_CARLO_PATHS
    steps = args.steps if args.steps is not None else MONTE_CARLO_STEPS
    burn_in = args.burn_in if args.burn_in is not None else steps // 10
    share = paths * (steps + burn_in) / (MONTE_CARLO_PATHS * (MONTE_CARLO_STEPS + MONTE_CARLO_STEPS // 10))
    game = load_game_for(
        "eval threshold",
        args.game,
        advice="--paths and --steps choose less Monte Carlo work",
        share=share,
    )
    for i, pol in ((1, pol1), (2, pol2)):
        if isinstance(pol, Threshold):
            pol.weight_matrix(game.n, f"--weight{i}")
    cm = cost_model(game)
    options = {
        k: v
        for k, v in (
            ("paths", args.paths),
            ("steps", args.steps),
            ("burn_in", args.burn_in),
            ("seed", args.seed),
        )
        if v is not None
    }
    executor = None
    if args.workers or args.scheduler is not None:
        from ..sweeps.execution import make_executor

        executor = make_executor(args.workers, args.scheduler)
    try:
        est = cm.estimate_policies(pol1, pol2, args.estimator or "auto", executor=executor, **options)
    except InadmissibleError as exc:
        return no_answer(args, f"NO ANSWER: {exc}")
    finally:
        if executor is not None:
            executor.close()
    if args.json:
        print_json({**est.to_dict(), "J_tilde_star": cm.error_model.J_tilde_star})
        return EXIT_OK
    print(f"game: {args.game}")
    print(est.format())
    return EXIT_OK
