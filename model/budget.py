"""How long a command will take, predicted from measured costs, and the refusal of one over the limit.

``benchmarks/bench_large.py`` times each stage of the pipeline on games of several sizes (the
seeded formation ring of ``examples/make_formation.py``; the certified solve on the families
of ``benchmarks/bench_families.py``) and writes ``model/data/measured_costs.json``: for each
stage, the time at the largest size measured and the exponent of a power law fitted to the
sizes measured.  A command predicts its time from those stages before it starts the work
(reading a game file costs its size times the measured rate), and refuses with the
prediction, one line, when it exceeds the time limit: :data:`TIME_LIMIT_S`, or
``$CCGAME_TIME_LIMIT`` seconds (``0`` for none).

The commands that run many solves (a comparison, the analyses, ``design``, the figures) are
measured whole by ``benchmarks/bench_commands.py`` on the same games at several sizes, and
predicted from that (stages ``command:NAME``); a comparison is predicted row by row, from each
method on each backend measured alone (:func:`compare_stages`), so that ``--methods`` and
``--backends`` change its prediction as they change its work.  The measurements are of the machine the
benchmark ran on (it is named in the file); on another machine the predictions scale with its
speed.  A sweep is predicted as one certified solve, a lower bound.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from .errors import OptionError, ProblemSizeError

__all__ = [
    "COMMAND_LABELS",
    "COMMAND_STAGES",
    "COMPARE_BASE",
    "ENV_TIME_LIMIT",
    "MEASURED_COSTS",
    "OWN_SOLVE",
    "TIME_LIMIT_S",
    "UNMEASURED_COMMAND",
    "StageCost",
    "check_command_time",
    "check_file_time",
    "compare_row_stage",
    "compare_stages",
    "stage_costs",
    "time_limit",
]

#: Seconds a command may be predicted to take before it refuses.
TIME_LIMIT_S = 30.0
#: Environment variable that sets the limit in seconds (``0``: no limit).
ENV_TIME_LIMIT = "CCGAME_TIME_LIMIT"
#: Where ``benchmarks/bench_large.py`` writes the measured stage costs.
MEASURED_COSTS = Path(__file__).resolve().parent / "data" / "measured_costs.json"

#: The stages each command runs after reading its game, by command.
COMMAND_STAGES: dict[str, tuple[str, ...]] = {
    "check": ("saddle_point", "error_model", "well_posedness"),
    "simulate": ("saddle_point", "error_model", "simulate"),
    "eval": ("saddle_point", "error_model", "evaluation"),
    "gradient": ("saddle_point", "error_model", "evaluation"),
    "solve": ("saddle_point", "error_model", "certified_solve"),
    "br": ("saddle_point", "error_model", "certified_solve"),
    "sweep": ("saddle_point", "error_model", "certified_solve"),
    "analyse": ("saddle_point", "error_model", "certified_solve"),
    "plot": ("saddle_point", "error_model", "certified_solve"),
    # Commands that run many solves are measured whole (benchmarks/bench_commands.py): the stage
    # "command:NAME" is the command itself, where measured; else one certified solve (a lower bound).
    # A comparison: its base here, its rows from the options (compare_stages).
    "compare": ("command:compare base",),
    "analyse efficiency": ("command:analyse efficiency",),
    "analyse policies": ("command:analyse policies",),
    "analyse no-equilibrium": ("command:analyse no-equilibrium",),
    "design": ("command:design",),
    "plot br": ("command:plot br",),
    "plot landscape": ("command:plot landscape",),
    "plot trajectories": ("command:plot trajectories",),
    "plot tradeoff": ("command:plot tradeoff",),
    # The Monte Carlo of a threshold player, measured whole at its default paths and steps (the
    # options scale the part above the plain stages); a solve also runs the Bernoulli game's.
    "solve threshold": ("saddle_point", "error_model", "certified_solve", "command:solve threshold"),
    "eval threshold": ("saddle_point", "error_model", "command:eval threshold"),
}
#: How a refusal names a command whose key is not what the user typed.
COMMAND_LABELS = {
    "solve threshold": "solve with a threshold player",
    "eval threshold": "eval with a threshold player",
}
#: What a command measured whole is predicted by where its own measurement is missing.
UNMEASURED_COMMAND = ("saddle_point", "error_model", "certified_solve")
#: The part of a comparison no row accounts for: the interpreter, reading the game, the reference
#: solve with its certificate.
COMPARE_BASE = "command:compare base"
#: The backend of the method that brings its own dense solve (NashOpt) in a row's stage name.
OWN_SOLVE = "own"


def compare_row_stage(part: str, method: str, backend: str) -> str:
    """The name of one part of one comparison row's cost: ``"command:compare warm mcp exact"``.

    Parameters
    ----------
    part : {"warm", "repeat", "shared"}
        The untimed first run (build, solve, certificate), one timed repeat, or (with the method
        ``"rows"``) what a row alone pays for the graphs the rows of its backend share.
    method : str
        The method.
    backend : str
        ``"exact"``, ``"structured"``, ``"truncated:T"``, or :data:`OWN_SOLVE`.

    Returns
    -------
    str
    """
    return f"command:compare {part} {method} {backend}"


def compare_stages(
    rows: Sequence[tuple[str, str | None, int | None]], repeat: int, path: Path | None = None
) -> tuple[list[str], dict[str, float]]:
    """The stages of a comparison of ``rows`` with ``repeat`` timed repeats each, and their units.

    ``benchmarks/bench_commands.py`` measures every method on every backend alone, the
    truncated series at a few ``t_p``: a row runs once untimed and ``repeat`` times timed, so
    it costs its ``warm`` stage and ``repeat`` units of its ``repeat`` stage; the rows of one
    backend share its graphs, and each after the first is credited the ``shared`` stage of that
    backend (negative units), at the sizes where that was measured only.  A row the file has no
    measurement of (a method added after the benchmark ran) is priced as the slowest method
    measured on its backend (on any backend, if none was).  A ``t_p`` not
    measured takes the stages of the smallest measured ``t_p`` above it; above them all, those
    of the largest, scaled by the ratio of the two (the series' work is linear in ``t_p``).

    Parameters
    ----------
    rows : sequence of (str, str or None, int or None)
        ``(method, sigma, truncation)`` of each row; ``sigma`` ``None`` for a method with
        its own solve.
    repeat : int
        Timed repeats per row.
    path : Path, optional
        The measurements (default :data:`MEASURED_COSTS`).

    Returns
    -------
    stages : list of str
        :data:`COMPARE_BASE`, two stages per row and one per backend with several rows.
    units : dict of str to float
        Units of work by stage (see :attr:`StageCost.units`).
    """
    measured, _ = stage_costs(path)
    names, units = [COMPARE_BASE], {}
    per_backend: dict[str, list[float]] = {}
    for method, sigma, truncation in rows:
        scale = 1.0
        if sigma is None:
            backend = OWN_SOLVE
        elif sigma == "truncated" and truncation is not None:
            prefix = compare_row_stage("warm", method, "truncated:")
            done = sorted(
                int(k[len(prefix) :]) for k in measured if k.startswith(prefix) and k[len(prefix) :].isdigit()
            )
            above = [t for t in done if t >= truncation]
            chosen = above[0] if above else (done[-1] if done else truncation)
            scale = 1.0 if above or not done else truncation / chosen
            backend = f"truncated:{chosen}"
        else:
            backend = sigma
        for part, count in (("warm", 1.0), ("repeat", float(repeat))):
            name = compare_row_stage(part, method, backend)
            if name not in measured:
                name = _stand_in(measured, part, backend) or name
            names.append(name)
            units[name] = max(units.get(name, 0.0), count * scale)
        if backend != OWN_SOLVE:
            per_backend.setdefault(backend, []).append(scale)
    # The rows of one backend share its graphs: each row after the first is credited what a
    # row measured alone paid for them (negative units), where that was measured.
    for backend, scales in per_backend.items():
        name = compare_row_stage("shared", "rows", backend)
        if len(scales) > 1 and name in measured:
            names.append(name)
            units[name] = -(len(scales) - 1) * min(scales)
    return names, units


def _stand_in(measured: dict[str, StageCost], part: str, backend: str) -> str | None:
    """The stage of the slowest row measured on ``backend`` (or on any) for ``part``."""
    rows = [
        c for k, c in measured.items() if k.startswith(f"command:compare {part} ") and "rows" not in k.split()
    ]
    same = [c for c in rows if c.name.endswith(f" {backend}")] or rows
    if not same:
        return None
    at = max(c.n_ref for c in same)  # compared at one size
    return max(same, key=lambda c: c.predict(at)).name


@dataclass(frozen=True)
class StageCost:
    """The measured cost of one stage: ``seconds · (n / n_ref)^exponent``.

    Attributes
    ----------
    name : str
        The stage's key (``"saddle_point"``, ``"load"``, ...).
    what : str
        What was timed, in words.
    n_ref : float
        The largest size measured (for ``"load"``: megabytes of the file).
    seconds : float
        The time measured there.
    exponent : float
        Growth exponent fitted to the sizes measured (1 for ``"load"``).
    units : float
        Units of work the measurement did, where the time is proportional to them (the
        Monte Carlo's paths times fine steps); 1 otherwise.
    points : tuple of (float, float)
        For a command measured whole: every size measured and its time, in increasing size;
        between them the prediction follows the measurements (a power law on each interval),
        outside them the power law with the larger of :attr:`exponent` and the end interval's.
    """

    name: str
    what: str
    n_ref: float
    seconds: float
    exponent: float
    units: float = 1.0
    points: tuple[tuple[float, float], ...] = ()

    def predict(self, size: float, units: float | None = None) -> float:
        """Predicted seconds at ``size`` (states, or megabytes for ``"load"``).

        Parameters
        ----------
        size : float
            The size.
        units : float, optional
            Units of work (see :attr:`units`); by default those measured.

        Returns
        -------
        float
        """
        scale = 1.0 if units is None else units / self.units
        pts = self.points
        if len(pts) < 2:
            return self.seconds * scale * (max(size, 0.0) / self.n_ref) ** self.exponent
        slopes = [math.log(t1 / t0) / math.log(n1 / n0) for (n0, t0), (n1, t1) in itertools.pairwise(pts)]
        k = sum(1 for n, _ in pts[1:-1] if n < size)  # the interval holding size, or an end one
        (n0, t0), slope = pts[k], slopes[k]
        if size < pts[0][0] or size > pts[-1][0]:
            (n0, t0) = pts[0] if size < pts[0][0] else pts[-1]
            slope = max(slope, self.exponent)
        return t0 * scale * (max(size, 0.0) / n0) ** slope

    def describe(self) -> str:
        """The measurement in words, for messages.

        Returns
        -------
        str
        """
        unit = "MB" if self.name == "load" else "states"
        growth = "" if self.name == "load" else f", growing like n^{self.exponent:.2g}"
        return f"{self.what} took {self.seconds:.3g} s at {self.n_ref:g} {unit}{growth}"


def stage_costs(path: Path | None = None) -> tuple[dict[str, StageCost], str]:
    """The measured stage costs and the machine they were measured on.

    Parameters
    ----------
    path : Path, optional
        The file ``benchmarks/bench_large.py`` writes (default :data:`MEASURED_COSTS`).

    Returns
    -------
    stages : dict of str to StageCost
        Empty when the file is missing or unreadable (then nothing is refused).
    machine : str
        The benchmark machine, in words.
    """
    try:
        data = json.loads((MEASURED_COSTS if path is None else path).read_text())
        stages = {
            name: StageCost(
                name=name,
                what=str(s["what"]),
                n_ref=float(s["n_ref"]),
                seconds=float(s["seconds"]),
                exponent=float(s["exponent"]),
                units=float(s.get("units", 1.0)),
                points=tuple(
                    (float(a), float(b))
                    for a, b in zip(
                        s.get("measured", {}).get("sizes", ()), s.get("measured", {}).get("seconds", ())
                    )
                )
                if name.startswith("command:")
                else (),
            )
            for name, s in data["stages"].items()
        }
        return stages, str(data.get("machine", "measured on the benchmark machine"))
    except (OSError, ValueError, KeyError, TypeError):
        return {}, ""


def time_limit() -> float:
    """The limit in seconds: ``$CCGAME_TIME_LIMIT`` if set (``0``: none), else :data:`TIME_LIMIT_S`.

    Returns
    -------
    float
        ``inf`` for no limit.

    Raises
    ------
    OptionError
        The variable is not a non-negative number.
    """
    text = os.environ.get(ENV_TIME_LIMIT)
    if text is None or not text.strip():
        return TIME_LIMIT_S
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (value >= 0.0):
        raise OptionError(f"{ENV_TIME_LIMIT} must be a number of seconds >= 0 (0 for no limit), got {text!r}")
    return math.inf if value == 0.0 else value


def _refuse(
    what: str, predicted: float, limit: float, worst: StageCost, machine: str, advice: str | None = None
) -> ProblemSizeError:
    return ProblemSizeError(
        f"{what} would take about {predicted:.3g} s, more than the {limit:g} s limit ({machine}: "
        f"{worst.describe()}); {advice + ', or ' if advice else ''}set {ENV_TIME_LIMIT}=SECONDS "
        "(0 for no limit) to run it anyway"
    )


def check_file_time(path: str | Path) -> None:
    """Refuse, before reading it, a game file that would take longer than the limit to read.

    Parameters
    ----------
    path : str or Path
        The game file (a missing one is left to :func:`model.load_game` to report).

    Raises
    ------
    ProblemSizeError
        Reading would exceed the limit.
    """
    limit = time_limit()
    stages, machine = stage_costs()
    load = stages.get("load")
    if load is None or not math.isfinite(limit):
        return
    try:
        megabytes = Path(path).stat().st_size / 1e6
    except OSError:
        return
    predicted = load.predict(megabytes)
    if predicted > limit:
        raise _refuse(f"reading {str(path)!r} ({megabytes:.3g} MB)", predicted, limit, load, machine)


def _predict(stage: StageCost, n: int, units: float | None) -> float:
    """A stage's prediction; a credit (negative units: what a comparison's rows share) only within
    the sizes it was measured at, where it cannot outgrow the rows it is taken from."""
    if (
        units is not None
        and units < 0
        and not (stage.points and stage.points[0][0] <= n <= stage.points[-1][0])
    ):
        return 0.0
    return stage.predict(n, units)


def check_command_time(
    command: str,
    n: int,
    units: Mapping[str, float] | None = None,
    stages_run: Sequence[str] | None = None,
    advice: str | None = None,
    share: float | None = None,
) -> float:
    """Refuse a command whose stages are predicted to take longer than the limit on a game of size ``n``.

    Parameters
    ----------
    command : str
        A key of :data:`COMMAND_STAGES` (the command line's command).
    n : int
        Dimension of the plant state.
    units : mapping of str to float, optional
        Units of work by stage (see :attr:`StageCost.units`).
    stages_run : sequence of str, optional
        The stages, instead of the command's.
    advice : str, optional
        What would make the command cheaper, for the refusal (``"run fewer rows with --methods"``).
    share : float, optional
        For a command measured whole: the share of the measured run's option-driven work this run
        does (``(points / 101)²`` for a grid of ``points`` per axis measured at 101); the part
        of the measurement above its stages' prediction (one solve) is scaled by it.  Default 1.

    Returns
    -------
    float
        The predicted seconds (0 when nothing was measured).

    Raises
    ------
    ProblemSizeError
        The prediction exceeds the limit.
    """
    limit = time_limit()
    stages, machine = stage_costs()
    names = COMMAND_STAGES.get(command, ()) if stages_run is None else tuple(stages_run)
    whole = [name for name in names if name.startswith("command:")]
    plain = [name for name in names if not name.startswith("command:")]
    # A command measured whole takes at least what its stages would (its own line is measured on
    # small games only): the larger of the two predictions, its own where it was measured (a
    # comparison: the rows measured).
    options = [plain or (list(UNMEASURED_COMMAND) if whole else [])]
    if any(name in stages for name in whole):
        options.append(whole)
    best: tuple[float, list[StageCost], list[float]] = (0.0, [], [])
    floor = 0.0  # the first option's prediction: what a command measured whole does at the least
    for k, option in enumerate(options):
        known = [stages[name] for name in option if name in stages]
        times = [_predict(s, n, (units or {}).get(s.name)) for s in known]
        if k == 0:
            floor = float(sum(times))
        elif share is not None and known:
            # Only the part above the floor depends on the options; each stage keeps its share of it.
            total = sum(times)
            scale = (floor + max(total - floor, 0.0) * share) / total if total > 0 else 0.0
            times = [t * scale for t in times]
        if known and sum(times) >= best[0]:
            best = (float(sum(times)), known, times)
    predicted, known, times = best
    if predicted > limit:
        worst = known[max(range(len(known)), key=times.__getitem__)]
        label = COMMAND_LABELS.get(command, command)
        raise _refuse(f"ccgame {label} on a game with n = {n}", predicted, limit, worst, machine, advice)
    return predicted
