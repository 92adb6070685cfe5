"""Scheduling policies: when each player sends the state to its own controller.

Write ``θ_i(k) ∈ {0, 1}`` for "player ``i`` does **not** transmit at step ``k``".
A policy fixes the law of ``θ_i``:

:class:`Bernoulli` ``(p)``
    The paper's coin flip: ``θ_i(k) = 1`` with probability ``p`` at every step,
    independently of everything (``p`` is the probability of *not*
    transmitting, the package's convention everywhere).
:class:`Periodic` ``(period, offset)``
    Transmit exactly at the steps ``k`` with ``k mod period = offset``.

Both are *open loop*: the schedule does not depend on the estimation error, so
the error covariance obeys the masked recursion with the step's mean
``m_i(k) = E θ_i(k)`` (:meth:`SchedulingPolicy.keep`), and the costs are exact
(:mod:`model.periodic`).  A closed-loop (event-triggered) policy is a subclass
with ``open_loop = False``: no covariance recursion closes for it, so its costs
are expectations under the stationary law of the error, by simulation.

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
    "Bernoulli",
    "Periodic",
    "SchedulingPolicy",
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


#: Policy classes by their ``kind`` (in the order of :data:`model.names.POLICY_CLASSES`).
POLICY_KINDS: dict[str, type[SchedulingPolicy]] = {cls.kind: cls for cls in (Bernoulli, Periodic)}
if tuple(POLICY_KINDS) != POLICY_CLASSES:
    raise ImportError(
        f"model.names.POLICY_CLASSES {POLICY_CLASSES} is not the policy classes {tuple(POLICY_KINDS)}"
    )


def policy_from_dict(data: Mapping[str, Any]) -> SchedulingPolicy:
    """The policy a :meth:`SchedulingPolicy.to_dict` describes.

    Parameters
    ----------
    data : mapping
        ``{"kind": "bernoulli", "p": ...}`` or ``{"kind": "periodic", "period": ..., "offset": ...}``.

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
    allowed = {"bernoulli": ("p",), "periodic": ("period", "offset")}[kind]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise PolicyError(f"a {kind} policy takes {', '.join(allowed)}, got {', '.join(unknown)}")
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
