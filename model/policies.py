"""Scheduling policies: when each player sends the state to its own controller.

Write ``θ_i(k) ∈ {0, 1}`` for "player ``i`` does **not** transmit at step ``k``".
A policy fixes the law of ``θ_i``:

:class:`Bernoulli` ``(p)``
    The paper's coin flip: ``θ_i(k) = 1`` with probability ``p`` at every step,
    independently of everything (``p`` is the probability of *not*
    transmitting, the package's convention everywhere).
:class:`Periodic` ``(period, offset)``
    Transmit exactly at the steps ``k`` with ``k mod period = offset``.
:class:`Threshold` ``(delta, weight)``
    Event-triggered: transmit when the pre-decision error ``e_i⁻ = (Φ e + w)_i``
    has ``e_i⁻' S_i e_i⁻ ≥ δ_i²``.

The first two are *open loop*: the schedule does not depend on the estimation error, so
the error covariance obeys the masked recursion with the step's mean
``m_i(k) = E θ_i(k)`` (:meth:`SchedulingPolicy.keep`), and the costs are exact
(:mod:`model.periodic`).  A closed-loop (event-triggered) policy is a subclass
with ``open_loop = False`` (:class:`Threshold`): no covariance recursion closes
for it, so its costs are expectations under the stationary law of the
post-reset error (:mod:`model.montecarlo`, exactly in one case by
:mod:`model.threshold`).

Policies are frozen, validated values; :func:`as_policy` turns a probability
into the Bernoulli policy it stands for, so that everything that took ``p``
takes a policy as well.
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from .errors import PolicyError
from .names import POLICY_CLASSES
from .validation import check_probability

__all__ = [
    "POLICY_KINDS",
    "WEIGHT_SYMMETRY_RTOL",
    "Bernoulli",
    "Periodic",
    "SchedulingPolicy",
    "Threshold",
    "as_policy",
    "policy_from_dict",
    "schedule_period",
]


class SchedulingPolicy(ABC):
    """What one player's scheduler does: the law of ``θ(k)``, "no transmission at step ``k``".

    Subclasses are frozen dataclasses that set :attr:`kind` and implement
    :meth:`keep`, :attr:`rate`, :attr:`cycle`, :meth:`to_dict` and :meth:`label`.
    """

    #: The name of the policy class, as ``to_dict()["kind"]`` and the command line write it.
    kind: ClassVar[str]
    #: Whether the schedule is independent of the estimation error (an exact covariance recursion holds).
    open_loop: ClassVar[bool] = True

    @abstractmethod
    def keep(self, k: int) -> float:
        """``E θ(k)``: the probability of *not* transmitting at step ``k``.

        Parameters
        ----------
        k : int
            The step, from 0.

        Returns
        -------
        float
        """

    @property
    @abstractmethod
    def rate(self) -> float:
        """Expected transmissions per step."""

    @property
    @abstractmethod
    def cycle(self) -> int:
        """Steps after which the law of ``θ`` repeats (1 for a stationary schedule)."""

    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """The policy as ``{"kind": ..., <its parameters>}``.

        Returns
        -------
        dict
        """

    @abstractmethod
    def label(self) -> str:
        """The policy in a few characters, e.g. ``"Bernoulli(p=0.4)"`` or ``"periodic(3, offset 1)"``.

        Returns
        -------
        str
        """


@dataclass(frozen=True)
class Bernoulli(SchedulingPolicy):
    """Transmit at each step with probability ``1 − p``, independently of everything.

    Parameters
    ----------
    p : float
        The probability of *not* transmitting, in ``[0, 1]``.

    Raises
    ------
    ProbabilityError
        ``p`` is not a number in ``[0, 1]``.

    Examples
    --------
    >>> Bernoulli(0.4).rate
    0.6
    """

    p: float
    kind: ClassVar[str] = "bernoulli"

    def __post_init__(self) -> None:
        object.__setattr__(self, "p", check_probability("p", self.p))

    def keep(self, k: int) -> float:
        return self.p

    @property
    def rate(self) -> float:
        return 1.0 - self.p

    @property
    def cycle(self) -> int:
        return 1

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "p": self.p}

    def label(self) -> str:
        return f"Bernoulli(p={self.p:.6g})"


def _check_integer(name: str, value: Any, minimum: int) -> int:
    # An integer (Python's or numpy's); a float, even a whole one, is refused: a period is a count of steps.
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise PolicyError(f"{name} must be an integer >= {minimum}, got {value!r}")
    value = int(value)
    if value < minimum:
        raise PolicyError(f"{name} must be an integer >= {minimum}, got {value}")
    return value


@dataclass(frozen=True)
class Periodic(SchedulingPolicy):
    """Transmit exactly at the steps ``k`` with ``k mod period = offset``.

    Parameters
    ----------
    period : int
        Steps between transmissions, at least 1 (1: every step).
    offset : int
        The step of the first transmission, in ``[0, period)``.

    Raises
    ------
    PolicyError
        ``period`` is not an integer ``>= 1`` or ``offset`` not an integer in ``[0, period)``.

    Examples
    --------
    >>> pol = Periodic(3, 1)
    >>> [pol.keep(k) for k in range(6)], pol.rate
    ([1.0, 0.0, 1.0, 1.0, 0.0, 1.0], 0.3333333333333333)
    """

    period: int
    offset: int = 0
    kind: ClassVar[str] = "periodic"

    def __post_init__(self) -> None:
        period = _check_integer("period", self.period, 1)
        offset = _check_integer("offset", self.offset, 0)
        if offset >= period:
            raise PolicyError(f"offset must be an integer in [0, {period}) for period {period}, got {offset}")
        object.__setattr__(self, "period", period)
        object.__setattr__(self, "offset", offset)

    def keep(self, k: int) -> float:
        return 0.0 if k % self.period == self.offset else 1.0

    @property
    def rate(self) -> float:
        return 1.0 / self.period

    @property
    def cycle(self) -> int:
        return self.period

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "period": self.period, "offset": self.offset}

    def label(self) -> str:
        return f"periodic({self.period}" + (f", offset {self.offset})" if self.offset else ")")


def _check_delta(value: Any) -> float:
    # A number >= 0, or +inf (never transmits); NaN, a negative number and anything else are refused.
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise PolicyError(f"delta must be a number >= 0 (or inf: never transmit), got {value!r}")
    delta = float(value)
    if not delta >= 0.0:  # NaN fails too
        raise PolicyError(f"delta must be a number >= 0 (or inf: never transmit), got {value!r}")
    return delta


def _check_weight(value: Any) -> tuple[tuple[float, ...], ...] | None:
    """``value`` as a symmetric positive definite matrix (a tuple of rows), ``None`` for the identity."""
    if value is None:
        return None
    import numpy as np

    try:
        S = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise PolicyError(f"weight must be a symmetric positive definite matrix, got {value!r}") from None
    if S.ndim == 0:
        S = S.reshape(1, 1)
    if S.ndim != 2 or S.shape[0] != S.shape[1] or S.size == 0:
        raise PolicyError(f"weight must be a square matrix, got shape {S.shape}")
    if not np.all(np.isfinite(S)):
        raise PolicyError(f"weight must have finite entries, got {S.tolist()}")
    if not np.allclose(S, S.T, rtol=WEIGHT_SYMMETRY_RTOL, atol=0.0):
        raise PolicyError(f"weight must be symmetric, got {S.tolist()}")
    S = 0.5 * (S + S.T)
    smallest = float(np.linalg.eigvalsh(S)[0])
    if not smallest > 0.0:
        raise PolicyError(
            f"weight must be positive definite, got {S.tolist()} (smallest eigenvalue {smallest:.3g})"
        )
    return tuple(tuple(float(v) for v in row) for row in S)


#: Relative asymmetry ``|S − S'|`` a threshold's weight may have (rounding of a matrix written in decimals).
WEIGHT_SYMMETRY_RTOL = 1e-10


@dataclass(frozen=True)
class Threshold(SchedulingPolicy):
    """Event-triggered: transmit when the error about to be estimated is large, ``e_i⁻' S e_i⁻ ≥ δ²``.

    At each step the scheduler sees its own pre-decision error ``e_i⁻ = (Φ e + w)_i``
    (it knows the state and what its controller believes) and transmits when
    ``e_i⁻' S e_i⁻ ≥ δ²``; the transmission zeroes its block of the error.  The
    controllers' estimators ignore what the absence of a message says, so the
    saddle-point controllers are those of the paper.

    ``δ = 0`` transmits at every step (the same as ``Bernoulli(0)``), ``δ = inf``
    never (``Bernoulli(1)``).  The rate is not a property of the policy: it
    depends on the game (:meth:`model.CostModel.estimate_policies`).

    Parameters
    ----------
    delta : float
        The threshold ``δ >= 0``, or ``math.inf``.
    weight : array_like, optional
        ``S``, symmetric positive definite, ``n × n`` for a game with ``n`` states (checked when the
        policy meets a game, :meth:`weight_matrix`); default the identity.  A scalar is a 1×1 matrix.

    Raises
    ------
    PolicyError
        ``delta`` negative, NaN or not a number; ``weight`` not square, not finite, not symmetric or
        not positive definite.

    Examples
    --------
    >>> pol = Threshold(1.5)
    >>> pol.label(), pol.open_loop
    ('threshold(delta=1.5)', False)
    >>> policy_from_dict(pol.to_dict()) == pol
    True
    """

    delta: float
    weight: tuple[tuple[float, ...], ...] | None = None
    kind: ClassVar[str] = "threshold"
    open_loop: ClassVar[bool] = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "delta", _check_delta(self.delta))
        object.__setattr__(self, "weight", _check_weight(self.weight))

    def keep(self, k: int) -> float:
        """Not defined: whether the player transmits depends on the error, not on the step.

        Parameters
        ----------
        k : int
            The step.

        Returns
        -------
        float
            Never returns.

        Raises
        ------
        PolicyError
            Always (a closed-loop policy has no open-loop probability of keeping silent).
        """
        raise PolicyError(
            f"{self.label()} depends on the estimation error: it has no probability of not transmitting at "
            "a given step"
        )

    @property
    def rate(self) -> float:
        """Not a property of the policy alone: the rate depends on the game (raises :class:`PolicyError`)."""
        equivalent = self.open_loop_equivalent()
        if equivalent is not None:
            return equivalent.rate
        raise PolicyError(
            f"the transmission rate of {self.label()} depends on the game: estimate it "
            "(model.CostModel.estimate_policies)"
        )

    @property
    def cycle(self) -> int:
        return 1

    def open_loop_equivalent(self) -> Bernoulli | None:
        """The open-loop policy this one is: ``Bernoulli(0)`` for ``δ = 0``, ``Bernoulli(1)`` for ``δ = inf``.

        Returns
        -------
        Bernoulli or None
            ``None`` for ``0 < δ < inf``.
        """
        if self.delta == 0.0:
            return Bernoulli(0.0)
        if self.delta == math.inf:
            return Bernoulli(1.0)
        return None

    def weight_matrix(self, n: int, name: str = "weight") -> Any:
        """``S`` as an ``n × n`` array, after checking its size against the game's.

        Parameters
        ----------
        n : int
            The game's number of states.
        name : str
            The field, for messages (e.g. ``"policy1.weight"`` or ``"--weight1"``).

        Returns
        -------
        numpy.ndarray

        Raises
        ------
        PolicyError
            ``S`` is not ``n × n``.
        """
        import numpy as np

        if self.weight is None:
            return np.eye(n)
        S = np.array(self.weight, dtype=float)
        if S.shape != (n, n):
            raise PolicyError(
                f"{name} must be {n}x{n} for a game with n = {n}, got {S.shape[0]}x{S.shape[1]}"
            )
        return S

    def to_dict(self) -> dict[str, Any]:
        """The policy as ``{"kind": "threshold", "delta": δ, "weight": S or None}``.

        ``δ = inf`` stays ``math.inf`` (JSON writes it ``null``, which :func:`policy_from_dict` reads back as inf).

        Returns
        -------
        dict
        """
        weight = None if self.weight is None else [list(row) for row in self.weight]
        return {"kind": self.kind, "delta": self.delta, "weight": weight}

    def label(self) -> str:
        text = f"threshold(delta={self.delta:.6g}"
        if self.weight is not None:
            rows = "; ".join(", ".join(f"{v:.6g}" for v in row) for row in self.weight)
            text += f", S=[{rows}]"
        return text + ")"


#: Policy classes by their ``kind`` (in the order of :data:`model.names.POLICY_CLASSES`).
POLICY_KINDS: dict[str, type[SchedulingPolicy]] = {cls.kind: cls for cls in (Bernoulli, Periodic, Threshold)}
if tuple(POLICY_KINDS) != POLICY_CLASSES:
    raise ImportError(
        f"model.names.POLICY_CLASSES {POLICY_CLASSES} is not the policy classes {tuple(POLICY_KINDS)}"
    )


def policy_from_dict(data: Mapping[str, Any]) -> SchedulingPolicy:
    """The policy a :meth:`SchedulingPolicy.to_dict` describes.

    Parameters
    ----------
    data : mapping
        ``{"kind": "bernoulli", "p": ...}``, ``{"kind": "periodic", "period": ..., "offset": ...}`` or
        ``{"kind": "threshold", "delta": ..., "weight": ...}`` (``delta`` ``None`` is inf, as JSON writes it).

    Returns
    -------
    SchedulingPolicy

    Raises
    ------
    PolicyError
        Not a mapping, an unknown kind, or missing or unknown parameters.
    """
    if not isinstance(data, Mapping):
        raise PolicyError(f"a policy must be a mapping with a 'kind', got {data!r}")
    kind = data.get("kind")
    if kind not in POLICY_KINDS:
        raise PolicyError(f"policy kind must be one of {list(POLICY_KINDS)}, got {kind!r}")
    params = {k: v for k, v in data.items() if k != "kind"}
    allowed = {"bernoulli": ("p",), "periodic": ("period", "offset"), "threshold": ("delta", "weight")}[kind]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise PolicyError(f"a {kind} policy takes {', '.join(allowed)}, got {', '.join(unknown)}")
    if kind == "threshold" and "delta" in params and params["delta"] is None:
        params["delta"] = math.inf  # JSON has no inf: a threshold policy's to_dict() is written with null
    try:
        return POLICY_KINDS[kind](**params)
    except TypeError:
        raise PolicyError(f"a {kind} policy needs {allowed[0]}, got {sorted(params)}") from None


def as_policy(value: Any, name: str = "policy") -> SchedulingPolicy:
    """``value`` as a policy: a policy itself, or a probability of not transmitting as its Bernoulli policy.

    Parameters
    ----------
    value : SchedulingPolicy or float
    name : str
        The argument's name, for messages.

    Returns
    -------
    SchedulingPolicy

    Raises
    ------
    PolicyError
        Neither a policy nor a number.
    ProbabilityError
        A number outside ``[0, 1]``.
    """
    if isinstance(value, SchedulingPolicy):
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
        raise PolicyError(
            f"{name} must be a scheduling policy or a probability of not transmitting, got {value!r}"
        )
    return Bernoulli(check_probability(name, value))


def schedule_period(*policies: SchedulingPolicy) -> int:
    """The period of a pair (or more) of open-loop schedules: the least common multiple of theirs.

    Parameters
    ----------
    *policies : SchedulingPolicy

    Returns
    -------
    int

    Examples
    --------
    >>> schedule_period(Periodic(4), Periodic(6), Bernoulli(0.5))
    12
    """
    return math.lcm(*(p.cycle for p in policies))
