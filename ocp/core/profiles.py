"""Time profiles of one scalar over one phase, with their derivatives.

Each profile is a frozen pydantic model (the YAML form) that builds a CasADi expression of the
absolute time ``t`` on a phase ``[t0, t1]``.  Derivatives are obtained by CasADi's symbolic
differentiation, so the numerical values (``Signal.evaluate``) and the symbolic ones used inside
a collocation NLP come from one definition.  The ``table`` profile is a C² cubic spline
(scipy's ``CubicSpline``, not-a-knot) through CSV samples; it is evaluated with scipy
numerically and as a piecewise polynomial symbolically, with the same coefficients.

YAML forms (``kind`` selects the profile; a bare number means ``hold``)::

    {kind: hold, value: 0.2}
    {kind: linear, start: 0.2, end: 0.3}
    {kind: smoothstep, start: 0.2, end: 0.3}        # septic: 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷
    {kind: exponential, base: -20, end: -100}       # eq. (268): base·(1 + exp(c τ)), c = ln(end/base − 1)/T
    {kind: sine, offset: 0.3, amplitude: 0.02, period: 1.0, phase: 0.0}
    {kind: table, file: leader.csv, column: z, time_column: t}
"""
from __future__ import annotations

import math
from functools import cached_property
from pathlib import Path
from typing import Annotated, Literal, Union

import casadi as ca
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, field_validator, model_validator

from ocp.core import caches
from ocp.core.maps import evaluate

MAX_ORDER = 4  # derivatives up to the 4th: the massive undamped leader needs d⁴/dt⁴ of the object


class _Profile(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    def expr(self, t: ca.SX, t0: float, t1: float) -> ca.SX:  # pragma: no cover - abstract
        raise NotImplementedError

    def check(self, t0: float, t1: float) -> None:
        """Raise ValueError when the profile cannot be used on ``[t0, t1]``."""

    def start_value(self, t0: float, t1: float) -> float:
        return float(ca.Function("v", [_T], [self.expr(_T, t0, t1)])(t0))

    def end_value(self, t0: float, t1: float) -> float:
        return float(ca.Function("v", [_T], [self.expr(_T, t0, t1)])(t1))


_T = ca.SX.sym("t")


def septic(tau):
    """Septic smoothstep σ(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ (σ(0)=0, σ(1)=1, zero 1st–3rd derivatives at both ends)."""
    return tau**4 * (35 - 84 * tau + 70 * tau**2 - 20 * tau**3)


class Hold(_Profile):
    kind: Literal["hold"] = "hold"
    value: float

    def expr(self, t, t0, t1):
        return self.value + 0 * t


class Linear(_Profile):
    kind: Literal["linear"]
    start: float
    end: float

    def expr(self, t, t0, t1):
        return self.start + (self.end - self.start) * (t - t0) / (t1 - t0)


class Smoothstep(_Profile):
    kind: Literal["smoothstep"]
    start: float
    end: float

    def expr(self, t, t0, t1):
        return self.start + (self.end - self.start) * septic((t - t0) / (t1 - t0))


class Exponential(_Profile):
    """Eq. (268): ``base (1 + exp(c (t − t0)))`` with ``c = ln(end/base − 1)/(t1 − t0)``.

    Starts at ``2·base`` and reaches ``end`` at ``t1``; the book requires ``c > 0``, i.e.
    ``end/base > 2`` (same sign, growing magnitude).
    """

    kind: Literal["exponential"]
    base: float
    end: float

    @model_validator(mode="after")
    def _ratio(self):
        if self.base == 0 or self.end / self.base <= 2.0:
            raise ValueError(
                "expected end/base > 2 (eq. (268) needs Fs/F0 > 2 so that c_f = ln(Fs/F0 − 1)/T > 0), "
                f"got end/base = {self.end}/{self.base}" + ("" if self.base == 0 else f" = {self.end / self.base:.6g}")
            )
        return self

    def expr(self, t, t0, t1):
        ratio = self.end / self.base - 1.0
        c = (math.log(ratio) if isinstance(ratio, float) else ca.log(ratio)) / (t1 - t0)
        return self.base * (1 + ca.exp(c * (t - t0)))


class Sine(_Profile):
    """``offset + amplitude sin(2π (t − t0)/period + phase)`` (phase in rad)."""

    kind: Literal["sine"]
    offset: float = 0.0
    amplitude: float
    period: float = Field(gt=0)
    phase: float = 0.0

    def expr(self, t, t0, t1):
        return self.offset + self.amplitude * ca.sin(2 * math.pi * (t - t0) / self.period + self.phase)


# Splines of table files, keyed by the file's content and the columns.  Kept out of the (frozen)
# model, whose __dict__ is what pydantic serializes and compares.
_SPLINES = caches.cache("profiles.splines", 64)


class Table(_Profile):
    """C² cubic spline through CSV samples (absolute times).  ``file`` is relative to the spec."""

    kind: Literal["table"]
    file: str
    column: str
    time_column: str = "t"
    _base_dir: Path = PrivateAttr(default=Path("."))

    def bind(self, base_dir: Path) -> "Table":
        obj = self.model_copy()
        obj._base_dir = Path(base_dir)
        return obj

    @property
    def spline(self):
        """The spline through the file's samples (made once per file content and columns)."""
        from ocp.core.input_files import read_text  # a regular file with a size cap, UTF-8 (ValueError → SpecError)

        path = self._base_dir / self.file
        if not path.exists():
            raise ValueError(f"expected an existing table file, {str(path)!r} does not exist")
        text = read_text(path, f"table {self.file!r}", "table file")
        key = (caches.text_digest(text), self.column, self.time_column)
        return _SPLINES.get_or_make(key, lambda: self._read(text))

    def _read(self, text: str):
        import io

        from scipy.interpolate import CubicSpline

        header = [h.strip() for h in text.split("\n", 1)[0].strip().split(",")]
        for name in (self.time_column, self.column):
            if name not in header:
                raise ValueError(f"expected a column {name!r} in table file {self.file!r}, its columns are {header}")
        try:
            data = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, ndmin=2)
        except ValueError as err:
            raise ValueError(f"table file {self.file!r}: expected comma-separated numbers below the header ({err})") from None
        if data.shape[1] != len(header):
            raise ValueError(f"table file {self.file!r}: expected {len(header)} values per row (the header's columns), got {data.shape[1]}")
        t = data[:, header.index(self.time_column)]
        v = data[:, header.index(self.column)]
        if len(t) < 4 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(v)):
            raise ValueError(f"table file {self.file!r}: expected >= 4 rows with strictly increasing, finite times")
        return CubicSpline(t, v, bc_type="not-a-knot")

    def check(self, t0, t1):
        x = self.spline.x
        if x[0] > t0 + 1e-12 or x[-1] < t1 - 1e-12:
            raise ValueError(f"expected table {self.file!r} to cover the phase [{t0:g}, {t1:g}] s, it covers [{x[0]:g}, {x[-1]:g}] s")

    def _pieces(self, t0: float, t1: float, x: np.ndarray | None = None) -> tuple[int, int]:
        """Indices ``i0 ≤ i < i1`` of the spline intervals that meet the phase ``[t0, t1]``.

        The first and last of them extend to ±∞, so a knot at ``t1`` takes the left polynomial:
        inside a phase its end is a limit from the inside (the 3rd derivative jumps at knots).
        ``x``: the spline's knots when the caller holds the spline already (each :attr:`spline`
        reads and hashes the file).
        """
        x = self.spline.x if x is None else x
        i0 = max(int(np.searchsorted(x, t0, side="right")) - 1, 0)
        i1 = min(int(np.searchsorted(x, t1, side="left")), len(x) - 1)
        return i0, max(i1, i0 + 1)

    def expr(self, t, t0, t1):
        sp = self.spline
        x, c = sp.x, sp.c  # c[k, i]: coefficient of (t - x_i)^(3-k) on [x_i, x_{i+1}]
        i0, i1 = self._pieces(t0, t1, x)
        out = 0
        for i in range(i0, i1):
            dt = t - x[i]
            poly = ((c[0, i] * dt + c[1, i]) * dt + c[2, i]) * dt + c[3, i]
            lo = -ca.inf if i == i0 else x[i]
            hi = ca.inf if i == i1 - 1 else x[i + 1]
            out = out + ca.if_else(ca.logic_and(t >= lo, t < hi), poly, 0)
        return out

    def numeric(self, t: np.ndarray, order: int, t0: float | None = None, t1: float | None = None) -> np.ndarray:
        """The ``order``-th derivative at ``t``; on a phase ``[t0, t1]`` exactly like :meth:`expr`."""
        t = np.asarray(t, dtype=float)
        if order > 3:
            return np.zeros_like(t)
        sp = self.spline
        if t0 is None or t1 is None:
            return sp(t, order)
        from scipy.interpolate import PPoly

        i0, i1 = self._pieces(t0, t1, sp.x)
        return PPoly(sp.c[:, i0:i1], sp.x[i0:i1 + 1], extrapolate=True)(t, order)


KINDS = ("hold", "linear", "smoothstep", "exponential", "sine", "table")


def _coerce(v):
    """A bare number means ``hold``; anything but a number or a mapping is refused."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return {"kind": "hold", "value": v}
    if v is None or isinstance(v, (dict, BaseModel)):
        return v
    raise ValueError(f"expected a number (held constant) or a profile mapping with kind one of {list(KINDS)}")


Profile = Annotated[
    Union[Hold, Linear, Smoothstep, Exponential, Sine, Table], Field(discriminator="kind")
]


class _With:
    """A profile read with some of its numbers replaced (symbols of the parameters ``theta``)."""

    def __init__(self, profile, fields: dict):
        self._profile, self._fields = profile, fields

    def expr(self, t, t0, t1):
        return type(self._profile).expr(self, t, t0, t1)

    def __getattr__(self, name):
        fields = self.__dict__["_fields"]
        return fields[name] if name in fields else getattr(self.__dict__["_profile"], name)


# Numeric signal Functions by key (:attr:`Signal._key`) and recent values
# (the most recent first out when they pass _KEPT_BYTES).  The profiles are frozen and compared by
# value, so an equal key is the same expression: the cached numbers are the ones a new Function
# would give.
_KEPT_FUNCTIONS = 256
_NUMERIC = caches.cache("profiles.signal_functions", _KEPT_FUNCTIONS)
_KEPT_BYTES = 64 * 2**20
_VALUES = caches.cache("profiles.signal_values", 4096, max_bytes=_KEPT_BYTES, weigh=lambda v: v.nbytes)


class Signal:
    """A vector of scalar profiles on one phase, with derivatives up to ``MAX_ORDER``.

    ``profiles[i]`` is the profile of component ``i`` on ``[t0, t1]``.  ``symbolic(t)`` gives the
    CasADi column of values; ``derivatives(t)`` gives all orders; ``evaluate(t, order)`` gives
    numbers of shape ``(len(t), n)``.

    Parameters
    ----------
    profiles : sequence of profiles
    t0, t1 : float
        The phase, s.
    theta : casadi.SX, optional
        The parameters' column (``Parameters.symbol``); with it, :meth:`parametric` gives the
        signal as an expression of ``(t, theta)``.
    fields : sequence of dict, optional
        Per component, the profile numbers that are expressions of ``theta`` (field name ->
        SX); the others keep the profile's numbers.
    """

    def __init__(self, profiles, t0: float, t1: float, theta: ca.SX | None = None, fields=None):
        self.profiles = tuple(profiles)
        self.t0, self.t1 = float(t0), float(t1)
        self.n = len(self.profiles)
        self._analytic = [i for i, p in enumerate(self.profiles) if not isinstance(p, Table)]
        self.theta = theta
        self.fields = tuple(fields) if fields is not None else tuple({} for _ in self.profiles)

    def _orders(self, profiles):
        exprs = [p.expr(_T, self.t0, self.t1) for p in profiles]
        orders = [ca.vertcat(*exprs) if exprs else ca.SX(0, 1)]
        for _ in range(MAX_ORDER):
            orders.append(ca.jacobian(orders[-1], _T))
        return orders

    def _build(self, profiles):
        return ca.Function("signal", [_T], self._orders(profiles), ["t"], [f"d{k}" for k in range(MAX_ORDER + 1)])

    @cached_property
    def function(self) -> ca.Function:
        """``signal(t) -> (d0, ..., d4)``: every derivative order as a CasADi Function."""
        return self._build(self.profiles)

    @cached_property
    def _numeric(self) -> ca.Function:
        return self._build([self.profiles[i] for i in self._analytic])

    @cached_property
    def parametric_function(self) -> ca.Function:
        """``signal_theta(t, theta) -> (d0, ..., d4)`` (ValueError without ``theta``)."""
        if self.theta is None:
            raise ValueError("expected a signal built with parameters theta")
        profs = [_With(p, f) if f else p for p, f in zip(self.profiles, self.fields)]
        return ca.Function("signal_theta", [_T, self.theta], self._orders(profs), ["t", "theta"],
                           [f"d{k}" for k in range(MAX_ORDER + 1)])

    def symbolic(self, t, order: int = 0):
        """CasADi expression (SX or MX) of the ``order``-th derivative at time ``t``."""
        return self.function(t)[order] if self.n else ca.DM(0, 1)

    def parametric(self, t, order: int = 0, theta=None):
        """The ``order``-th derivative at ``t`` in the parameters: an expression of ``(t, theta)``.

        ``theta`` defaults to the signal's own symbol; any value or symbol of its shape (SX,
        MX, numbers) may be given instead.
        """
        return self.parametric_function(t, self.theta if theta is None else theta)[order]

    @cached_property
    def _key(self):
        """The analytic profiles and the phase: equal keys, equal numbers (None: not hashable)."""
        key = (tuple(self.profiles[i] for i in self._analytic), self.t0, self.t1)
        try:
            hash(key)
        except TypeError:
            return None
        return key

    def _orders_at(self, t: np.ndarray) -> np.ndarray:
        """Every order of the analytic components at ``t``, shape ``(MAX_ORDER + 1, len(analytic), len(t))``.

        Shared by equal signals (:data:`_NUMERIC`, :data:`_VALUES`): the variants of a sweep
        rebuild their tasks but evaluate the same prescribed signals on the same grids, and one
        evaluation serves every order asked for.
        """
        key = self._key
        if key is None:
            fn = self._numeric
        else:
            vkey = (key, t.tobytes())
            vals = _VALUES.get(vkey)
            if vals is not None:
                return vals
            fn = _NUMERIC.get_or_make(key, lambda: self._numeric)
        vals = np.stack([v.reshape(len(self._analytic), t.size) for v in evaluate(fn, t.size, t[None, :])])
        vals.flags.writeable = False
        if key is not None:
            _VALUES.put(vkey, vals)
        return vals

    def evaluate(self, t, order: int = 0) -> np.ndarray:
        """Numbers of the ``order``-th derivative, shape ``(len(t), n)``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((t.size, self.n))
        if self._analytic:
            out[:, self._analytic] = self._orders_at(t)[order].T
        for i, p in enumerate(self.profiles):
            if isinstance(p, Table):
                out[:, i] = p.numeric(t, order, self.t0, self.t1)
        return out


__all__ = ["Profile", "Signal", "septic", "Hold", "Linear", "Smoothstep", "Exponential", "Sine", "Table", "MAX_ORDER", "_coerce"]
