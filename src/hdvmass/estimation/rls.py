"""Recursive least squares (RLS) on the longitudinal model, thesis section 3.1.

The model is the linear regression of thesis eq. 3.2, ``y_k = phi_k theta``.
For the mass problem (thesis eq. 4.1) it is scalar::

    phi = F_traction - F_aero                 [N]
    y   = a + mu g cos(gamma) + g sin(gamma)  [m/s^2]
    theta = 1/m                               [1/kg]

so ``R`` (the regularisation of eqs. 3.7/3.9) is in N^2 and ``theta0`` in 1/kg.
Every variant also takes a vector theta (``n_params > 1``); by convention
``theta[0]`` is always ``1/m``, which is what :func:`mass_from_theta` inverts.

Four variants share one interface (:class:`RlsVariant`):

=========================  ===============================  =========================
config                     update                           bounded without excitation
=========================  ===============================  =========================
SlidingWindowConfig        finite window, eq. 3.25           R > 0 in the window normal
                                                             equations + estimate hold
ConstantForgettingConfig   eqs. 3.12, 3.22, 3.23             trace(P) clamp
ExponentialResettingConfig eq. 3.27 (Lai & Bernstein)        by design: P <= 1/min eig(R, R_inf)
VahidiConfig               two forgetting factors            per-parameter P clamp
                           (Vahidi et al. 2005)
=========================  ===============================  =========================

Shapes: a record is ``phi`` of shape (n_scenarios, n_steps) for one parameter
or (n_scenarios, n_steps, n_params), and ``y`` of shape (n_scenarios, n_steps).
One sample of all scenarios, for :func:`step`, drops the time axis. The time
recursion is the only loop; the sliding window's batch :func:`run` has none.

Either call the generic functions, which dispatch on the config's type::

    state = init_state(cfg, n_scenarios)
    state, theta_hat = step(cfg, state, phi_k, y_k)
    result = run(cfg, phi, y)           # RlsResult(theta_hat, p_cov, mass_kg, ...)

or take the variant object (:data:`SLIDING_WINDOW`, :data:`CONSTANT_FORGETTING`,
:data:`EXPONENTIAL_RESETTING`, :data:`VAHIDI_TWO_FACTOR`) that
:func:`variant_for` returns; both satisfy :class:`RlsVariant`.

Masses come out clipped to a plausible range (:class:`MassRange`), never NaN:
theta <= 0 or tiny maps to ``mass_max_kg``, see :func:`mass_from_theta`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np

from hdvmass.errors import ConfigError, DataError
from hdvmass.physics.vehicle import G_MPS2

__all__ = [
    "CONSTANT_FORGETTING",
    "EXPONENTIAL_RESETTING",
    "SLIDING_WINDOW",
    "VAHIDI_TWO_FACTOR",
    "ConstantForgettingConfig",
    "ConstantForgettingState",
    "ExponentialResettingConfig",
    "ExponentialResettingState",
    "MassRange",
    "RlsConfig",
    "RlsResult",
    "RlsState",
    "RlsVariant",
    "SlidingWindowConfig",
    "SlidingWindowState",
    "VahidiConfig",
    "VahidiState",
    "grade_rad_from_vahidi_theta",
    "init_state",
    "mass_from_theta",
    "run",
    "step",
    "vahidi_regressor",
    "variant_for",
]

FloatArray = np.ndarray


# ---------------------------------------------------------------------------
# Config validation helpers: every message names the field, the value and
# the allowed range, so a bad params.yaml entry is found without a debugger.
# ---------------------------------------------------------------------------


def _bad(owner: str, name: str, value: Any, allowed: str) -> ConfigError:
    return ConfigError(f"{owner}.{name} = {value!r} is invalid: must be {allowed}")


def _check_real(owner: str, name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise _bad(owner, name, value, "a real number")
    v = float(value)
    if not math.isfinite(v):
        raise _bad(owner, name, value, "finite")
    return v


def _check_open_unit(owner: str, name: str, value: Any) -> float:
    # forgetting factors live in (0, 1] (thesis, below eq. 3.20)
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise _bad(owner, name, value, "a real number in (0, 1]")
    v = float(value)
    if not (0.0 < v <= 1.0):  # also rejects NaN
        raise _bad(owner, name, value, "in (0, 1]")
    return v


def _check_positive(owner: str, name: str, value: Any) -> float:
    v = _check_real(owner, name, value)
    if v <= 0.0:
        raise _bad(owner, name, value, "> 0 and finite")
    return v


def _check_vector(owner: str, name: str, value: Any) -> tuple[float, ...]:
    arr = np.atleast_1d(np.asarray(value, dtype=object))
    if arr.ndim != 1 or arr.size == 0:
        raise _bad(owner, name, value, "a number or a non-empty 1-D sequence of numbers")
    return tuple(_check_real(owner, f"{name}[{i}]", v) for i, v in enumerate(arr.tolist()))


def _check_spd(owner: str, name: str, value: Any, n: int) -> tuple[tuple[float, ...], ...]:
    """Scalar r -> r I, 1-D d -> diag(d), 2-D -> as given; must be symmetric positive definite."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise _bad(owner, name, value, "a positive number, a positive diagonal or an SPD matrix") from None
    if arr.ndim == 0:
        arr = float(arr) * np.eye(n)
    elif arr.ndim == 1:
        if arr.shape != (n,):
            raise _bad(owner, name, value, f"a scalar, {n} diagonal entries or an {n}x{n} matrix")
        arr = np.diag(arr)
    elif arr.shape != (n, n):
        raise _bad(owner, name, value, f"a scalar, {n} diagonal entries or an {n}x{n} matrix")
    if not np.isfinite(arr).all():
        raise _bad(owner, name, value, "finite")
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=0.0):
        raise _bad(owner, name, value, "symmetric")
    eig = np.linalg.eigvalsh(arr)
    if eig[0] <= 0.0:
        raise _bad(owner, name, value, f"positive definite (> 0); smallest eigenvalue is {eig[0]:g}")
    return tuple(tuple(float(v) for v in row) for row in arr)


def _read_only(a: Any) -> FloatArray:
    # configs are frozen; the arrays they hand out (cached) must not be edited behind their back
    arr = np.array(a, dtype=float)
    arr.flags.writeable = False
    return arr


class _RegularisedPrior:
    """theta_0 and R of eq. 3.7 (P0 = R^-1), which the sliding window, the constant forgetting and the
    exponential resetting share: their checks in ``__post_init__`` and the read-only arrays the
    updates use. The dataclasses that mix it in declare the fields ``theta0``, ``regularisation`` and
    ``mass_range``."""

    theta0: Any
    regularisation: Any
    mass_range: "MassRange"

    def _check_prior(self, owner: str) -> None:
        theta0 = _check_vector(owner, "theta0", self.theta0)
        object.__setattr__(self, "theta0", theta0)
        object.__setattr__(self, "regularisation", _check_spd(owner, "regularisation", self.regularisation,
                                                              len(theta0)))
        if not isinstance(self.mass_range, MassRange):
            raise _bad(owner, "mass_range", self.mass_range, "a MassRange")

    @property
    def n_params(self) -> int:
        return len(self.theta0)

    @cached_property
    def r_matrix(self) -> FloatArray:
        return _read_only(self.regularisation)

    @cached_property
    def theta0_vector(self) -> FloatArray:
        return _read_only(self.theta0)


# ---------------------------------------------------------------------------
# Mass from theta
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class MassRange:
    """Plausible vehicle masses: the estimate 1/theta is clipped into it.

    The defaults span a light van to a 60 t road train; what falls outside
    is not a mass but an unexcited or diverged estimate.
    """

    mass_min_kg: float = 1_000.0
    mass_max_kg: float = 100_000.0

    def __post_init__(self) -> None:
        lo = _check_positive("MassRange", "mass_min_kg", self.mass_min_kg)
        hi = _check_positive("MassRange", "mass_max_kg", self.mass_max_kg)
        if hi <= lo:
            raise _bad("MassRange", "mass_max_kg", self.mass_max_kg, f"> mass_min_kg = {lo!r}")
        object.__setattr__(self, "mass_min_kg", lo)
        object.__setattr__(self, "mass_max_kg", hi)

    @property
    def theta_min_per_kg(self) -> float:
        return 1.0 / self.mass_max_kg

    @property
    def theta_max_per_kg(self) -> float:
        return 1.0 / self.mass_min_kg


def mass_from_theta(theta_per_kg: FloatArray, mass_range: MassRange) -> tuple[FloatArray, FloatArray]:
    """Return ``(mass_kg, clipped)`` for theta = 1/m.

    theta is clipped to [1/mass_max_kg, 1/mass_min_kg] before the reciprocal,
    so theta <= 0 or tiny gives ``mass_max_kg`` (not inf, not negative) and a
    huge theta gives ``mass_min_kg``; ``clipped`` flags those samples. NaN
    cannot reach here: inputs are checked finite and every variant is bounded.
    """
    theta = np.asarray(theta_per_kg, dtype=float)
    clipped_theta = np.clip(theta, mass_range.theta_min_per_kg, mass_range.theta_max_per_kg)
    return 1.0 / clipped_theta, clipped_theta != theta


# ---------------------------------------------------------------------------
# Common protocol and result
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class RlsResult:
    """A whole record through one variant.

    theta_hat: (S, T) for one parameter, (S, T, n) otherwise: the estimate
        after sample k.
    p_cov: (S, T) or (S, T, n, n): the covariance P_k (for the sliding window,
        the inverse of the window's information matrix, eq. 3.25).
    mass_kg: (S, T): 1/theta_hat[..., 0], clipped to the config's MassRange.
    mass_clipped: (S, T) bool: where that clip was active.
    """

    theta_hat: FloatArray
    p_cov: FloatArray
    mass_kg: FloatArray
    mass_clipped: FloatArray


@runtime_checkable
class RlsConfig(Protocol):
    """What every variant's config has."""

    @property
    def n_params(self) -> int: ...

    @property
    def mass_range(self) -> MassRange: ...


@runtime_checkable
class RlsState(Protocol):
    """What every variant's state has: the estimate after the last sample."""

    @property
    def theta_hat(self) -> FloatArray: ...  # (n_scenarios, n_params)

    @property
    def p_cov(self) -> FloatArray: ...  # (n_scenarios, n_params, n_params)


ConfigT = TypeVar("ConfigT", contravariant=True)
StateT = TypeVar("StateT")


class RlsVariant(Protocol[ConfigT, StateT]):
    """The interface each variant object implements (swap variants by swapping configs)."""

    def init_state(self, config: ConfigT, n_scenarios: int) -> StateT: ...

    def step(self, config: ConfigT, state: StateT, phi: FloatArray, y: FloatArray) -> tuple[StateT, FloatArray]: ...

    def run(self, config: ConfigT, phi: FloatArray, y: FloatArray) -> RlsResult: ...


# ---------------------------------------------------------------------------
# Input checks shared by the variants
# ---------------------------------------------------------------------------


def _all_finite(arr: FloatArray) -> bool:
    # one read-only pass: NaN and inf propagate into the sum; only if the sum is not finite
    # (a bad value, or finite values overflowing it) look element by element
    return math.isfinite(float(np.add.reduce(arr, axis=None))) or bool(np.isfinite(arr).all())


def _first_bad(arr: FloatArray) -> tuple[int, ...]:
    return tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])


def _check_record(n_params: int, phi: Any, y: Any) -> tuple[FloatArray, FloatArray, bool]:
    """-> phi (S, T, n), y (S, T), and whether phi came without a parameter axis."""
    phi_a = np.asarray(phi, dtype=float)
    y_a = np.asarray(y, dtype=float)
    if y_a.ndim != 2 or y_a.shape[0] < 1 or y_a.shape[1] < 1:
        raise DataError(f"y has shape {y_a.shape}: must be (n_scenarios >= 1, n_steps >= 1)")
    squeeze = phi_a.ndim == 2
    if squeeze:
        if n_params != 1:
            raise DataError(
                f"phi has shape {phi_a.shape} but the config has n_params = {n_params}: "
                f"must be (n_scenarios, n_steps, {n_params})"
            )
        phi_a = phi_a[:, :, None]
    if phi_a.ndim != 3 or phi_a.shape[:2] != y_a.shape or phi_a.shape[2] != n_params:
        allowed = f"{y_a.shape} or {y_a.shape + (1,)}" if n_params == 1 else f"{y_a.shape + (n_params,)}"
        raise DataError(
            f"phi has shape {np.shape(phi)} and y {y_a.shape}: phi must be {allowed} (n_params = {n_params})"
        )
    if not _all_finite(phi_a):
        raise DataError(f"phi is NaN or inf at (scenario, step, param) = {_first_bad(phi_a)}: must be finite")
    if not _all_finite(y_a):
        raise DataError(f"y is NaN or inf at (scenario, step) = {_first_bad(y_a)}: must be finite")
    return phi_a, y_a, squeeze


def _check_sample(n_params: int, n_scenarios: int, phi: Any, y: Any) -> tuple[FloatArray, FloatArray, bool]:
    """-> phi (S, n), y (S,), and whether phi came without a parameter axis."""
    phi_a = np.asarray(phi, dtype=float)
    y_a = np.asarray(y, dtype=float)
    if y_a.shape != (n_scenarios,):
        raise DataError(f"y has shape {y_a.shape}: must be (n_scenarios,) = ({n_scenarios},)")
    squeeze = phi_a.ndim == 1
    if squeeze:
        if n_params != 1:
            raise DataError(f"phi has shape {phi_a.shape}: must be ({n_scenarios}, {n_params})")
        phi_a = phi_a[:, None]
    if phi_a.shape != (n_scenarios, n_params):
        raise DataError(f"phi has shape {np.shape(phi)}: must be ({n_scenarios}, {n_params})" +
                        (f" or ({n_scenarios},)" if n_params == 1 else ""))
    if not np.isfinite(phi_a).all():
        raise DataError(f"phi is NaN or inf at (scenario, param) = {_first_bad(phi_a)}: must be finite")
    if not np.isfinite(y_a).all():
        raise DataError(f"y is NaN or inf at scenario {_first_bad(y_a)[0]}: must be finite")
    return phi_a, y_a, squeeze


def _check_n_scenarios(n_scenarios: Any) -> int:
    if isinstance(n_scenarios, bool) or not isinstance(n_scenarios, (int, np.integer)) or n_scenarios < 1:
        raise DataError(f"n_scenarios = {n_scenarios!r} is invalid: must be an integer >= 1")
    return int(n_scenarios)


def _result(theta: FloatArray, p_cov: FloatArray, squeeze: bool, mass_range: MassRange) -> RlsResult:
    """theta (S, T, n), p_cov (S, T, n, n) -> RlsResult, squeezed for a scalar record."""
    mass_kg, clipped = mass_from_theta(theta[..., 0], mass_range)
    if squeeze:
        theta, p_cov = theta[..., 0], p_cov[..., 0, 0]
    return RlsResult(theta_hat=theta, p_cov=p_cov, mass_kg=mass_kg, mass_clipped=clipped)


# ---------------------------------------------------------------------------
# Small linear algebra on stacks of (n, n) SPD matrices. n is 1 or 2 in this
# project, so those get closed forms (numpy's batched LAPACK calls cost more
# in call overhead than the arithmetic); larger n falls back to numpy.
# ---------------------------------------------------------------------------


def _spd_inv(a: FloatArray) -> FloatArray:
    n = a.shape[-1]
    if n == 1:
        return 1.0 / a
    if n == 2:
        a00, a01, a11 = a[..., 0, 0], a[..., 0, 1], a[..., 1, 1]
        inv_det = 1.0 / (a00 * a11 - a01 * a01)
        out = np.empty_like(a)
        out[..., 0, 0] = a11 * inv_det
        out[..., 1, 1] = a00 * inv_det
        out[..., 0, 1] = out[..., 1, 0] = -a01 * inv_det
        return out
    return np.linalg.inv(a)


def _matvec(a: FloatArray, v: FloatArray) -> FloatArray:
    return np.einsum("...ij,...j->...i", a, v)


def _dot(u: FloatArray, v: FloatArray) -> FloatArray:
    return np.einsum("...i,...i->...", u, v)


def _symmetrise(a: FloatArray) -> FloatArray:
    # rounding in the rank-1 downdate makes P drift off symmetric; keep it exactly symmetric
    return 0.5 * (a + np.swapaxes(a, -1, -2))


# ===========================================================================
# 1. Sliding window (finite window), thesis eq. 3.25
# ===========================================================================


@dataclass(frozen=True)
class SlidingWindowConfig(_RegularisedPrior):
    """Finite-window least squares, thesis eq. 3.25, with the regularisation of 3.7/3.9.

    window_samples: samples N in the window (the newest N); the thesis uses
        2 min at 100 Hz = 12000. (Eq. 3.25's l_w = N - 1.) Until N samples
        have arrived the window simply grows.
    regularisation: R of eq. 3.7, phi-units^2 (N^2 for eq. 4.1): a positive
        scalar (R I), n positive diagonal entries, or an SPD matrix.
    theta0: prior theta_0 of eq. 3.7 (1/kg for eq. 4.1); its length sets n_params.
    min_data_weight: w in [0, 1). The window's data weight is
        1 - trace((Phi'Phi + R)^-1 R) / n (scalar: S/(S + R)): the share of
        the estimate the data carry rather than the prior. While it is below
        w the previous estimate is held (theta0 before any excitation),
        because the pure window solution relaxes to theta0 once the window
        holds no excitation. A held estimate carries at most 1 - w of the
        prior (0.1 % by default). 0 disables the hold (the bare eq. 3.25).
    mass_range: clip range for mass_kg.
    """

    window_samples: int = 12_000
    regularisation: Any = 1.0e6
    theta0: Any = 1.0e-4
    min_data_weight: float = 0.999
    mass_range: MassRange = field(default_factory=MassRange)

    def __post_init__(self) -> None:
        owner = "SlidingWindowConfig"
        n_w = self.window_samples
        if isinstance(n_w, bool) or not isinstance(n_w, (int, np.integer)) or n_w < 1:
            raise _bad(owner, "window_samples", n_w, "an integer >= 1")
        object.__setattr__(self, "window_samples", int(n_w))
        self._check_prior(owner)
        w = _check_real(owner, "min_data_weight", self.min_data_weight)
        if not (0.0 <= w < 1.0):
            raise _bad(owner, "min_data_weight", self.min_data_weight, "in [0, 1)")
        object.__setattr__(self, "min_data_weight", w)


class _Ring:
    """The window's last N products, shared by successive states (see SlidingWindowState)."""

    __slots__ = ("buffer", "count")

    def __init__(self, n_scenarios: int, window: int, n_channels: int) -> None:
        self.buffer = np.zeros((n_scenarios, window, n_channels))
        self.count = 0  # samples pushed so far


@dataclass(frozen=True)
class SlidingWindowState:
    """State of the streaming sliding window.

    The window's sums are running sums: the new sample's products are added and
    the leaving sample's subtracted, O(1) per sample. Subtracting from a running
    sum loses what rounding put into it: after a strongly excited stretch the
    sum of phi^2 is ~1e13 N^2 and its rounding error ~1e-3 N^2, which does not
    go away when the window later holds phi ~ 0 and the true sum is tiny.
    Neumaier's compensated summation carries that rounding error in ``comp``
    so the window sum is exact to ~eps * |window sum| + O(k eps^2 sum|x|),
    however large the history was (tests: a history 1e8 times the window sum,
    where an uncompensated running sum is visibly off).

    ``ring`` holds the products still in the window. Copying it every step
    would cost O(N), so it is updated in place and shared with the returned
    state: each state can be stepped once (a second step raises).
    """

    theta_hat: FloatArray  # (S, n) the output after the last sample (held when unexcited)
    p_cov: FloatArray  # (S, n, n) (Phi'Phi + R)^-1 over the window
    sums: FloatArray  # (S, c) running window sums: upper triangle of phi phi', then phi y
    comp: FloatArray  # (S, c) Neumaier compensation of `sums`
    ring: _Ring
    n_seen: int


def _n_outer(n: int) -> int:
    return n * (n + 1) // 2


def _products(phi: FloatArray, y: FloatArray) -> FloatArray:
    """(..., n), (...) -> (..., c): upper triangle of phi phi' (row major), then phi y."""
    n = phi.shape[-1]
    iu = np.triu_indices(n)
    return np.concatenate([phi[..., iu[0]] * phi[..., iu[1]], phi * y[..., None]], axis=-1)


def _unpack_info(sums: FloatArray, n: int) -> tuple[FloatArray, FloatArray]:
    """(..., c) window sums -> Phi'Phi (..., n, n), Phi'y (..., n)."""
    m = _n_outer(n)
    iu = np.triu_indices(n)
    info = np.empty(sums.shape[:-1] + (n, n))
    info[..., iu[0], iu[1]] = sums[..., :m]
    info[..., iu[1], iu[0]] = sums[..., :m]
    # sums of squares are >= 0; compensated subtraction can leave -eps-sized values
    diag = np.arange(n)
    info[..., diag, diag] = np.maximum(info[..., diag, diag], 0.0)
    return info, sums[..., m:]


def _neumaier_add(s: FloatArray, c: FloatArray, x: FloatArray) -> tuple[FloatArray, FloatArray]:
    # Neumaier (1974): the rounding error of s + x is exactly (s - t) + x when |s| >= |x|,
    # else (x - t) + s; accumulate it in c instead of losing it.
    t = s + x
    err = np.where(np.abs(s) >= np.abs(x), (s - t) + x, (x - t) + s)
    return t, c + err


def _window_solve(
    config: SlidingWindowConfig, info: FloatArray, b: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Window normal equations -> (theta (..., n), P (..., n, n), data weight (...))."""
    r = config.r_matrix
    # eq. 3.25 minimised like 3.9: theta = (Phi'Phi + R)^-1 (Phi'y + R theta0)
    p = _spd_inv(info + r)
    theta = _matvec(p, b + r @ config.theta0_vector)
    # the prior's share of the estimate is trace(P R)/n; the data carry the rest
    weight = 1.0 - np.einsum("...ij,ji->...", p, r) / config.n_params
    return theta, p, weight


def _sw_init_state(config: SlidingWindowConfig, n_scenarios: int) -> SlidingWindowState:
    s = _check_n_scenarios(n_scenarios)
    n = config.n_params
    c = _n_outer(n) + n
    p0 = np.broadcast_to(np.linalg.inv(config.r_matrix), (s, n, n)).copy()
    return SlidingWindowState(
        theta_hat=np.broadcast_to(config.theta0_vector, (s, n)).copy(),
        p_cov=p0,
        sums=np.zeros((s, c)),
        comp=np.zeros((s, c)),
        ring=_Ring(s, config.window_samples, c),
        n_seen=0,
    )


def _sw_step(
    config: SlidingWindowConfig, state: SlidingWindowState, phi: Any, y: Any
) -> tuple[SlidingWindowState, FloatArray]:
    if not isinstance(state, SlidingWindowState):
        raise DataError(f"state is a {type(state).__name__}: must be a SlidingWindowState")
    s, n = state.theta_hat.shape
    if n != config.n_params or state.ring.buffer.shape[1] != config.window_samples:
        raise DataError("state was made for another SlidingWindowConfig (n_params or window_samples differ)")
    if state.ring.count != state.n_seen:
        raise DataError(
            f"this SlidingWindowState (after {state.n_seen} samples) was already stepped: "
            "states share the window buffer, so step only the newest one"
        )
    phi_a, y_a, squeeze = _check_sample(n, s, phi, y)
    n_w = config.window_samples
    if n == 1:
        new = np.empty((s, 2))
        np.multiply(phi_a[:, 0], phi_a[:, 0], out=new[:, 0])
        np.multiply(phi_a[:, 0], y_a, out=new[:, 1])
    else:
        new = _products(phi_a, y_a)
    slot = state.n_seen % n_w
    sums, comp = _neumaier_add(state.sums, state.comp, new)
    if state.n_seen >= n_w:
        # eq. 3.25: the sample k - N leaves the window
        sums, comp = _neumaier_add(sums, comp, -state.ring.buffer[:, slot])
    state.ring.buffer[:, slot] = new
    state.ring.count += 1
    total = sums + comp
    if n == 1:
        # scalar eq. 3.25 as 3.9: theta = (sum phi y + R theta0) / (sum phi^2 + R)
        r = config.regularisation[0][0]
        p_s = 1.0 / (np.maximum(total[:, 0], 0.0) + r)
        theta = ((total[:, 1] + r * config.theta0[0]) * p_s)[:, None]
        p, weight = p_s[:, None, None], 1.0 - r * p_s
    else:
        info, b = _unpack_info(total, n)
        theta, p, weight = _window_solve(config, info, b)
    # hold the previous output while the window carries less than min_data_weight data
    theta = np.where((weight >= config.min_data_weight)[:, None], theta, state.theta_hat)
    out = SlidingWindowState(theta_hat=theta, p_cov=p, sums=sums, comp=comp, ring=state.ring, n_seen=state.n_seen + 1)
    return out, (theta[:, 0] if squeeze else theta.copy())


def _blocked_window_sums(x: FloatArray, window: int) -> FloatArray:
    """Sum of the newest `window` samples along axis 1 at every step, without a loop.

    A cumulative sum differenced N apart (C_k - C_{k-N}) cancels catastrophically
    once C is large: its rounding error grows with the whole history. Instead the
    time axis is cut in blocks of N; the window ending at k = bN + r is the
    prefix r of block b plus the suffix from r+1 of block b-1, two partial sums
    over at most N samples each and never a difference. For phi^2 both are sums
    of non-negative terms, so the error is ~N eps relative, whatever came before.
    """
    s, t = x.shape[:2]
    if window >= t:
        return np.cumsum(x, axis=1)
    n_blocks = -(-t // window)
    if n_blocks * window != t:
        padded = np.zeros((s, n_blocks * window) + x.shape[2:])
        padded[:, :t] = x
        x = padded
    xb = x.reshape((s, n_blocks, window) + x.shape[2:])
    out = np.cumsum(xb, axis=2)  # prefix sums within each block
    suffix = np.cumsum(xb[:, :-1, ::-1], axis=2)[:, :, ::-1]  # suffix[b, j] = sum x[b, j:]
    out[:, 1:, : window - 1] += suffix[:, :, 1:]
    return out.reshape((s, n_blocks * window) + x.shape[2:])[:, :t]


def _hold(theta: FloatArray, valid: FloatArray, theta0: FloatArray) -> FloatArray:
    """Forward-fill theta (S, T, n) in place over samples where `valid` (S, T) is False; theta0 before the first valid.

    Unexcited samples are usually few, so work on them only: each maximal run of
    invalid samples within a row takes the sample just before the run, or theta0
    if the run starts the row.
    """
    bad = np.flatnonzero(~valid)  # row-major flat indices into (S, T)
    if bad.size == 0:
        return theta
    n_steps = valid.shape[1]
    col = bad % n_steps
    starts = np.ones(bad.size, dtype=bool)
    starts[1:] = (np.diff(bad) != 1) | (col[1:] == 0)
    run = np.cumsum(starts) - 1
    source = (bad[starts] - 1)[run]  # a valid sample (or -1 / the previous row's end, then unused)
    from_prior = (col[starts] == 0)[run]
    src = np.maximum(source, 0)
    # (row, col) indexing writes through to `theta` even when it is a strided view
    fill = np.where(from_prior[:, None], theta0, theta[src // n_steps, src % n_steps])
    theta[bad // n_steps, col] = fill
    return theta


def _sw_run(config: SlidingWindowConfig, phi: Any, y: Any) -> RlsResult:
    n = config.n_params
    if n == 1:
        return _sw_run_scalar(config, phi, y)
    phi_a, y_a, squeeze = _check_record(n, phi, y)
    sums = _blocked_window_sums(_products(phi_a, y_a), config.window_samples)
    info, b = _unpack_info(sums, n)
    theta, p, weight = _window_solve(config, info, b)
    if config.min_data_weight > 0.0:
        theta = _hold(theta, weight >= config.min_data_weight, config.theta0_vector)
    return _result(theta, p, squeeze, config.mass_range)


def _sw_run_scalar(config: SlidingWindowConfig, phi: Any, y: Any) -> RlsResult:
    """Scalar fast path: the same algebra on (S, T) arrays, a few passes over memory."""
    phi_a, y_a, squeeze = _check_record(1, phi, y)
    phi2 = phi_a[:, :, 0]
    r = config.regularisation[0][0]
    theta0 = config.theta0[0]
    s_phiphi = _blocked_window_sums(phi2 * phi2, config.window_samples)
    s_phiy = _blocked_window_sums(phi2 * y_a, config.window_samples)
    # eq. 3.25 solved as 3.9 for a scalar: theta = (sum phi y + R theta0) / (sum phi^2 + R)
    denom = s_phiphi
    denom += r
    p = np.reciprocal(denom, out=denom)
    s_phiy += r * theta0
    theta = np.multiply(s_phiy, p, out=s_phiy)
    w = config.min_data_weight
    if w > 0.0:
        # data weight S/(S+R) >= w  <=>  P <= (1 - w)/R
        theta = _hold(theta[:, :, None], p <= (1.0 - w) / r, config.theta0_vector)[:, :, 0]
    mass_kg, clipped = mass_from_theta(theta, config.mass_range)
    if squeeze:
        return RlsResult(theta_hat=theta, p_cov=p, mass_kg=mass_kg, mass_clipped=clipped)
    return RlsResult(theta_hat=theta[:, :, None], p_cov=p[:, :, None, None], mass_kg=mass_kg, mass_clipped=clipped)


# ===========================================================================
# 2. Constant-rate forgetting, thesis eqs. 3.12, 3.22, 3.23
# ===========================================================================


@dataclass(frozen=True)
class ConstantForgettingConfig(_RegularisedPrior):
    """RLS with a constant forgetting factor, eqs. 3.21-3.23, started at theta0 with P0 = R^-1.

    forgetting: lambda in (0, 1]; 1 is the growing window of eq. 3.20, whose
        estimate equals the regularised batch solution 3.9.
    regularisation: R (P0 = R^-1), as for SlidingWindowConfig.
    theta0: prior; its length sets n_params.
    covariance_trace_max: bound on trace(P); None means trace(R^-1) (never
        less certain than the prior). Without excitation eq. 3.22 is
        P <- P/lambda: P grows as lambda^-k (1e52 after 2 min at 100 Hz with
        lambda = 0.99, inf with 0.9) - the estimator windup the thesis warns
        of. When trace(P) exceeds the bound, P is scaled down to it: that keeps
        P symmetric positive definite with its directions, bounds every
        eigenvalue, and in a direction with no excitation P/lambda * lambda
        leaves P where it was. While the bound is not reached this is exactly
        eq. 3.22.
    """

    forgetting: float = 0.9995
    regularisation: Any = 1.0e6
    theta0: Any = 1.0e-4
    covariance_trace_max: float | None = None
    mass_range: MassRange = field(default_factory=MassRange)

    def __post_init__(self) -> None:
        owner = "ConstantForgettingConfig"
        object.__setattr__(self, "forgetting", _check_open_unit(owner, "forgetting", self.forgetting))
        self._check_prior(owner)
        if self.covariance_trace_max is not None:
            object.__setattr__(
                self, "covariance_trace_max", _check_positive(owner, "covariance_trace_max", self.covariance_trace_max)
            )

    @cached_property
    def trace_max(self) -> float:
        if self.covariance_trace_max is not None:
            return self.covariance_trace_max
        return float(np.trace(np.linalg.inv(self.r_matrix)))


@dataclass(frozen=True)
class ConstantForgettingState:
    theta_hat: FloatArray  # (S, n)
    p_cov: FloatArray  # (S, n, n)


def _cf_init_state(config: ConstantForgettingConfig, n_scenarios: int) -> ConstantForgettingState:
    s = _check_n_scenarios(n_scenarios)
    n = config.n_params
    return ConstantForgettingState(
        theta_hat=np.broadcast_to(config.theta0_vector, (s, n)).copy(),
        p_cov=np.broadcast_to(np.linalg.inv(config.r_matrix), (s, n, n)).copy(),
    )


def _cf_update(
    theta: FloatArray, p: FloatArray, phi: FloatArray, y: FloatArray, lam: float, trace_max: float
) -> tuple[FloatArray, FloatArray]:
    """One sample of all scenarios: theta (S, n), P (S, n, n), phi (S, n), y (S,)."""
    if theta.shape[1] == 1:
        # scalar: the same equations on (S,) arrays, without einsum's overhead
        p_s, phi_s, th_s = p[:, 0, 0], phi[:, 0], theta[:, 0]
        p_phi = p_s * phi_s
        denom = lam + phi_s * p_phi
        k = p_phi / denom  # eq. 3.23
        th_new = th_s + k * (y - phi_s * th_s)  # eq. 3.12
        # eq. 3.22; for a scalar (P - K P phi)/lambda = P/(lambda + phi^2 P), computed without the cancellation
        p_new = p_s / denom
        p_new = np.minimum(p_new, trace_max)  # covariance bound, see ConstantForgettingConfig
        return th_new[:, None], p_new[:, None, None]
    p_phi = _matvec(p, phi)
    # eq. 3.23: K_k = P_{k-1} phi' / (lambda + phi P_{k-1} phi')
    k = p_phi / (lam + _dot(phi, p_phi))[:, None]
    # eq. 3.12: theta_k = theta_{k-1} + K_k (y_k - phi_k theta_{k-1})
    th_new = theta + k * (y - _dot(phi, theta))[:, None]
    # eq. 3.22: P_k = (P_{k-1} - P_{k-1} phi' phi P_{k-1} / (lambda + phi P phi')) / lambda
    p_new = _symmetrise((p - k[:, :, None] * p_phi[:, None, :]) / lam)
    trace = np.einsum("sii->s", p_new)
    scale = trace_max / np.maximum(trace, trace_max)  # 1 below the bound; no overflow for tiny traces
    return th_new, p_new * scale[:, None, None]


def _cf_step(
    config: ConstantForgettingConfig, state: ConstantForgettingState, phi: Any, y: Any
) -> tuple[ConstantForgettingState, FloatArray]:
    if not isinstance(state, ConstantForgettingState):
        raise DataError(f"state is a {type(state).__name__}: must be a ConstantForgettingState")
    s, n = state.theta_hat.shape
    if n != config.n_params:
        raise DataError(f"state has n_params = {n}, config {config.n_params}")
    phi_a, y_a, squeeze = _check_sample(n, s, phi, y)
    theta, p = _cf_update(state.theta_hat, state.p_cov, phi_a, y_a, config.forgetting, config.trace_max)
    return ConstantForgettingState(theta, p), (theta[:, 0] if squeeze else theta.copy())


def _loop_run(
    update: Any, theta0: FloatArray, p0: FloatArray, phi: FloatArray, y: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The time recursion shared by the matrix variants: (S, T, n), (S, T) -> theta (S, T, n), P (S, T, n, n)."""
    s, t, n = phi.shape
    theta_out = np.empty((s, t, n))
    p_out = np.empty((s, t, n, n))
    theta, p = theta0, p0
    # time-major copies make each sample one contiguous read
    phi_t = np.ascontiguousarray(phi.transpose(1, 0, 2))
    y_t = np.ascontiguousarray(y.T)
    for k in range(t):
        theta, p = update(theta, p, phi_t[k], y_t[k])
        theta_out[:, k] = theta
        p_out[:, k] = p
    return theta_out, p_out


def _scalar_loop_buffers(phi: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Time-major copies of a scalar record (each sample one contiguous row) and time-major outputs."""
    phi_t = np.ascontiguousarray(phi[:, :, 0].T)
    y_t = np.ascontiguousarray(y.T)
    return phi_t, y_t, np.empty_like(phi_t), np.empty_like(phi_t)


def _scalar_result(theta_t: FloatArray, p_t: FloatArray, squeeze: bool, mass_range: MassRange) -> RlsResult:
    theta, p = theta_t.T.copy(), p_t.T.copy()
    return _result(theta[:, :, None], p[:, :, None, None], squeeze, mass_range)


def _cf_run_scalar(config: ConstantForgettingConfig, phi: FloatArray, y: FloatArray, squeeze: bool) -> RlsResult:
    """The scalar recursion of _cf_update, the same arithmetic in the same order, on preallocated rows:
    per-sample numpy call overhead, not arithmetic, is what a time loop costs here."""
    phi_t, y_t, th_out, p_out = _scalar_loop_buffers(phi, y)
    lam, p_max = config.forgetting, config.trace_max
    th = np.full(phi_t.shape[1], config.theta0[0])
    p = np.full(phi_t.shape[1], 1.0 / config.regularisation[0][0])
    p_phi, den, e = np.empty_like(th), np.empty_like(th), np.empty_like(th)
    mul, add, sub, div, minimum = np.multiply, np.add, np.subtract, np.divide, np.minimum
    for k in range(phi_t.shape[0]):
        f = phi_t[k]
        mul(p, f, out=p_phi)
        mul(f, p_phi, out=den)
        add(den, lam, out=den)  # lambda + phi P phi
        div(p_phi, den, out=p_phi)  # eq. 3.23: K
        mul(f, th, out=e)
        sub(y_t[k], e, out=e)
        mul(p_phi, e, out=e)
        th = add(th, e, out=th_out[k])  # eq. 3.12
        p = div(p, den, out=p_out[k])  # eq. 3.22 (scalar form)
        minimum(p, p_max, out=p)  # covariance bound
    return _scalar_result(th_out, p_out, squeeze, config.mass_range)


def _cf_run(config: ConstantForgettingConfig, phi: Any, y: Any) -> RlsResult:
    phi_a, y_a, squeeze = _check_record(config.n_params, phi, y)
    if config.n_params == 1:
        return _cf_run_scalar(config, phi_a, y_a, squeeze)
    st = _cf_init_state(config, phi_a.shape[0])
    lam, trace_max = config.forgetting, config.trace_max
    def update(th: FloatArray, pp: FloatArray, f: FloatArray, yy: FloatArray) -> tuple[FloatArray, FloatArray]:
        return _cf_update(th, pp, f, yy, lam, trace_max)

    theta, p = _loop_run(update, st.theta_hat, st.p_cov, phi_a, y_a)
    return _result(theta, p, squeeze, config.mass_range)


# ===========================================================================
# 3. Exponential resetting, thesis eq. 3.27 (Lai & Bernstein)
# ===========================================================================


@dataclass(frozen=True)
class ExponentialResettingConfig(_RegularisedPrior):
    """Exponential resetting, eq. 3.27: P_k^-1 = lambda P_{k-1}^-1 + (1 - lambda) R_inf + phi_k' phi_k.

    (The thesis writes phi_{k-1} in 3.27; the sample used is the one the
    estimate is updated with, as in 3.13.) Constant forgetting drives the
    information P^-1 to zero without excitation; here it relaxes to R_inf
    instead, so by design, for every k,
    ``lambda_min(P_k^-1) >= min(lambda_min(R), lambda_min(R_inf))``, i.e. P is
    bounded without any clamp. The estimate follows eq. 3.12 with K_k = P_k phi_k'
    (generalised-forgetting RLS of Lai & Bernstein): the resetting term acts on
    the information only, so with phi = 0 the estimate is held exactly.

    forgetting: lambda in (0, 1]. regularisation: R (P0 = R^-1).
    regularisation_inf: R_inf, SPD; None means R.
    """

    forgetting: float = 0.9995
    regularisation: Any = 1.0e6
    regularisation_inf: Any = None
    theta0: Any = 1.0e-4
    mass_range: MassRange = field(default_factory=MassRange)

    def __post_init__(self) -> None:
        owner = "ExponentialResettingConfig"
        object.__setattr__(self, "forgetting", _check_open_unit(owner, "forgetting", self.forgetting))
        self._check_prior(owner)
        r_inf = self.regularisation
        if self.regularisation_inf is not None:
            r_inf = _check_spd(owner, "regularisation_inf", self.regularisation_inf, self.n_params)
        object.__setattr__(self, "regularisation_inf", r_inf)

    @cached_property
    def r_inf_matrix(self) -> FloatArray:
        return _read_only(self.regularisation_inf)

    @property
    def p_cov_bound(self) -> float:
        """Upper bound on every eigenvalue of P_k, for all k and all data."""
        lo = min(np.linalg.eigvalsh(self.r_matrix)[0], np.linalg.eigvalsh(self.r_inf_matrix)[0])
        return float(1.0 / lo)


@dataclass(frozen=True)
class ExponentialResettingState:
    theta_hat: FloatArray  # (S, n)
    p_cov: FloatArray  # (S, n, n) = information^-1
    information: FloatArray  # (S, n, n) P^-1, the quantity eq. 3.27 propagates


def _er_init_state(config: ExponentialResettingConfig, n_scenarios: int) -> ExponentialResettingState:
    s = _check_n_scenarios(n_scenarios)
    n = config.n_params
    r = config.r_matrix
    return ExponentialResettingState(
        theta_hat=np.broadcast_to(config.theta0_vector, (s, n)).copy(),
        p_cov=np.broadcast_to(np.linalg.inv(r), (s, n, n)).copy(),
        information=np.broadcast_to(r, (s, n, n)).copy(),
    )


def _er_update(
    theta: FloatArray, info: FloatArray, phi: FloatArray, y: FloatArray, lam: float, reset: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """reset = (1 - lambda) R_inf. Returns theta, information, P."""
    if theta.shape[1] == 1:
        phi_s, th_s = phi[:, 0], theta[:, 0]
        h = lam * info[:, 0, 0] + reset[0, 0] + phi_s * phi_s  # eq. 3.27
        p = 1.0 / h
        th_new = th_s + p * phi_s * (y - phi_s * th_s)  # eq. 3.12, K = P_k phi_k (3.13)
        return th_new[:, None], h[:, None, None], p[:, None, None]
    # eq. 3.27: P_k^-1 = lambda P_{k-1}^-1 + (1 - lambda) R_inf + phi_k' phi_k
    h = lam * info + reset + phi[:, :, None] * phi[:, None, :]
    p = _spd_inv(h)
    # eqs. 3.12-3.13: theta_k = theta_{k-1} + P_k phi_k' (y_k - phi_k theta_{k-1})
    th_new = theta + _matvec(p, phi) * (y - _dot(phi, theta))[:, None]
    return th_new, h, p


def _er_step(
    config: ExponentialResettingConfig, state: ExponentialResettingState, phi: Any, y: Any
) -> tuple[ExponentialResettingState, FloatArray]:
    if not isinstance(state, ExponentialResettingState):
        raise DataError(f"state is a {type(state).__name__}: must be an ExponentialResettingState")
    s, n = state.theta_hat.shape
    if n != config.n_params:
        raise DataError(f"state has n_params = {n}, config {config.n_params}")
    phi_a, y_a, squeeze = _check_sample(n, s, phi, y)
    lam = config.forgetting
    theta, h, p = _er_update(state.theta_hat, state.information, phi_a, y_a, lam, (1.0 - lam) * config.r_inf_matrix)
    return ExponentialResettingState(theta, p, h), (theta[:, 0] if squeeze else theta.copy())


def _er_run_scalar(config: ExponentialResettingConfig, phi: FloatArray, y: FloatArray, squeeze: bool) -> RlsResult:
    """The scalar recursion of _er_update on preallocated rows (see _cf_run_scalar)."""
    phi_t, y_t, th_out, p_out = _scalar_loop_buffers(phi, y)
    lam = config.forgetting
    reset = (1.0 - lam) * config.regularisation_inf[0][0]
    th = np.full(phi_t.shape[1], config.theta0[0])
    h = np.full(phi_t.shape[1], config.regularisation[0][0])
    f2, e = np.empty_like(th), np.empty_like(th)
    mul, add, sub, div = np.multiply, np.add, np.subtract, np.divide
    for k in range(phi_t.shape[0]):
        f = phi_t[k]
        mul(h, lam, out=h)
        add(h, reset, out=h)
        mul(f, f, out=f2)
        add(h, f2, out=h)  # eq. 3.27
        p = div(1.0, h, out=p_out[k])
        mul(f, th, out=e)
        sub(y_t[k], e, out=e)
        mul(p, f, out=f2)
        mul(f2, e, out=e)
        th = add(th, e, out=th_out[k])  # eq. 3.12 with K = P_k phi_k
    return _scalar_result(th_out, p_out, squeeze, config.mass_range)


def _er_run(config: ExponentialResettingConfig, phi: Any, y: Any) -> RlsResult:
    phi_a, y_a, squeeze = _check_record(config.n_params, phi, y)
    if config.n_params == 1:
        return _er_run_scalar(config, phi_a, y_a, squeeze)
    s, t, n = phi_a.shape
    st = _er_init_state(config, s)
    lam = config.forgetting
    reset = (1.0 - lam) * config.r_inf_matrix
    theta_out = np.empty((s, t, n))
    p_out = np.empty((s, t, n, n))
    theta, h = st.theta_hat, st.information
    phi_t = np.ascontiguousarray(phi_a.transpose(1, 0, 2))
    y_t = np.ascontiguousarray(y_a.T)
    for k in range(t):
        theta, h, p = _er_update(theta, h, phi_t[k], y_t[k], lam, reset)
        theta_out[:, k] = theta
        p_out[:, k] = p
    return _result(theta_out, p_out, squeeze, config.mass_range)


# ===========================================================================
# 4. Mass + grade with two forgetting factors (Vahidi, Stefanopoulou & Peng 2005)
# ===========================================================================


@dataclass(frozen=True)
class VahidiConfig:
    """Two-parameter mass + grade RLS with one forgetting factor per parameter.

    After Vahidi, Stefanopoulou & Peng (2005), Vehicle System Dynamics 43(1):
    mass is (piecewise) constant and wants slow forgetting, grade varies along
    the road and wants fast forgetting; one lambda cannot serve both. (Only
    the paper's abstract could be consulted while writing this; the update
    below is our reading of its multiple-forgetting RLS with the modified
    gain, checked here by its properties, not against the paper's numbers.)

    Parameter / regressor layout (build them with :func:`vahidi_regressor`)::

        m a = F_t - F_aero - m g (mu cos(gamma) + sin(gamma))
        y     = a                                   [m/s^2]  kinematic (dv/dt of wheel speed)
        phi   = [F_t - F_aero,  -g]                 [N, m/s^2]
        theta = [1/m,  mu cos(gamma) + sin(gamma)]  [1/kg, -]

    theta[1] = sqrt(1 + mu^2) sin(gamma + atan(mu)) carries rolling
    resistance and grade together; :func:`grade_rad_from_vahidi_theta` takes
    the grade out given mu. ``y`` must be the kinematic acceleration: an
    accelerometer reads a + g sin(gamma), which would cancel the grade out of
    the model.

    Update, per sample (a_i = phi_i^2 P_i / lambda_i)::

        L_i   = (P_i / lambda_i) phi_i / (1 + a_1 + a_2)
        theta <- theta + L (y - phi theta)
        P_i   <- (1 - L_i phi_i) P_i / lambda_i,   then  P_i <- min(P_i, P_max,i)

    Each parameter has its own covariance and forgetting (the "vector"
    forgetting); the common denominator 1 + a_1 + a_2 is the paper's ad hoc
    modification of the gain: with separate denominators (lambda_i + phi_i^2 P_i)
    both parameters would each correct the whole prediction error and
    together over-correct it; with the common one the a-posteriori error is
    e / (1 + a_1 + a_2), never over-corrected. With lambda_1 = lambda_2 it is
    ordinary RLS with the cross-covariance dropped; with phi_2 = 0 it is
    exactly scalar constant forgetting for 1/m.

    Dropping the cross-covariance has a price: the net force has a large mean,
    which the grade term absorbs quickly, so the mass learns only from the
    force's variation. Its error decays with a time constant of roughly
    1 / ((1 - lambda_1) rho) samples, rho = var(phi_1) / mean(phi_1^2)
    (~0.65 for pedal pressed/released; the defaults at 100 Hz then settle to
    0.1 % in ~100 s of excitation). With lambda_1 = 1 the gain dies before the
    mass has converged - keep lambda_1 < 1.

    forgetting_mass, forgetting_grade: lambda_1, lambda_2 in (0, 1]
        (defaults: memories of 10 s and 2 s at 100 Hz).
    regularisation: R = diag(r_1, r_2) (P0 = R^-1): two positive numbers, or
        one for both.
    theta0: (1/m_0, theta2_0).
    p_max: per-parameter covariance clamp (two numbers); None means P0. It is
        what bounds P_1 while F_t - F_aero ~ 0 (lambda^-k windup otherwise);
        phi_2 = -g never vanishes, so P_2 stays bounded by its excitation.
    """

    forgetting_mass: float = 0.999
    forgetting_grade: float = 0.995
    regularisation: Any = (1.0e6, 1.0)
    theta0: Any = (1.0e-4, 0.0)
    p_max: Any = None
    mass_range: MassRange = field(default_factory=MassRange)

    def __post_init__(self) -> None:
        owner = "VahidiConfig"
        object.__setattr__(self, "forgetting_mass", _check_open_unit(owner, "forgetting_mass", self.forgetting_mass))
        object.__setattr__(self, "forgetting_grade", _check_open_unit(owner, "forgetting_grade", self.forgetting_grade))
        theta0 = _check_vector(owner, "theta0", self.theta0)
        if len(theta0) != 2:
            raise _bad(owner, "theta0", self.theta0, "two numbers (1/m_0, theta2_0)")
        object.__setattr__(self, "theta0", theta0)
        reg = np.atleast_1d(np.asarray(self.regularisation, dtype=object))
        if reg.ndim != 1 or reg.size not in (1, 2):
            raise _bad(owner, "regularisation", self.regularisation, "one or two positive numbers (diag R)")
        r = tuple(_check_positive(owner, f"regularisation[{i}]", v) for i, v in enumerate(reg.tolist()))
        object.__setattr__(self, "regularisation", r * 2 if len(r) == 1 else r)
        if self.p_max is not None:
            pm = np.atleast_1d(np.asarray(self.p_max, dtype=object))
            if pm.ndim != 1 or pm.size != 2:
                raise _bad(owner, "p_max", self.p_max, "None or two positive numbers")
            p_max = tuple(_check_positive(owner, f"p_max[{i}]", v) for i, v in enumerate(pm.tolist()))
            object.__setattr__(self, "p_max", p_max)
        if not isinstance(self.mass_range, MassRange):
            raise _bad(owner, "mass_range", self.mass_range, "a MassRange")

    @property
    def n_params(self) -> int:
        return 2

    @cached_property
    def p0(self) -> FloatArray:
        return _read_only(1.0 / np.array(self.regularisation))

    @cached_property
    def p_max_vector(self) -> FloatArray:
        return self.p0 if self.p_max is None else _read_only(self.p_max)

    @cached_property
    def theta0_vector(self) -> FloatArray:
        return _read_only(self.theta0)


@dataclass(frozen=True)
class VahidiState:
    theta_hat: FloatArray  # (S, 2)
    p_diag: FloatArray  # (S, 2): P_1, P_2

    @property
    def p_cov(self) -> FloatArray:
        out = np.zeros(self.p_diag.shape + (2,))
        out[:, 0, 0], out[:, 1, 1] = self.p_diag[:, 0], self.p_diag[:, 1]
        return out


def vahidi_regressor(
    net_force_n: FloatArray, accel_mps2: FloatArray, g_mps2: float = G_MPS2
) -> tuple[FloatArray, FloatArray]:
    """phi (S, T, 2) and y (S, T) of the VahidiConfig layout.

    net_force_n: F_t - F_aero [N]; accel_mps2: kinematic acceleration dv/dt [m/s^2].
    """
    f = np.asarray(net_force_n, dtype=float)
    a = np.asarray(accel_mps2, dtype=float)
    if f.shape != a.shape:
        raise DataError(f"net_force_n has shape {f.shape} and accel_mps2 {a.shape}: must be equal")
    return np.stack([f, np.full_like(f, -g_mps2)], axis=-1), a


def grade_rad_from_vahidi_theta(theta2: FloatArray, rolling_coef: float) -> FloatArray:
    """gamma from theta_2 = mu cos(gamma) + sin(gamma) = sqrt(1 + mu^2) sin(gamma + atan(mu))."""
    mu = float(rolling_coef)
    s = np.clip(np.asarray(theta2, dtype=float) / math.hypot(1.0, mu), -1.0, 1.0)
    return np.arcsin(s) - math.atan(mu)


def _vh_init_state(config: VahidiConfig, n_scenarios: int) -> VahidiState:
    s = _check_n_scenarios(n_scenarios)
    return VahidiState(
        theta_hat=np.broadcast_to(config.theta0_vector, (s, 2)).copy(),
        p_diag=np.broadcast_to(config.p0, (s, 2)).copy(),
    )


def _vh_update(
    theta: FloatArray, p: FloatArray, phi: FloatArray, y: FloatArray, inv_lam: FloatArray, p_max: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """theta (S, 2), P diag (S, 2), phi (S, 2), y (S,); inv_lam = (1/lambda_1, 1/lambda_2)."""
    p_l = p * inv_lam  # P_i / lambda_i
    a = phi * phi * p_l
    # modified gain: one denominator for both parameters
    den = 1.0 + a[:, 0] + a[:, 1]
    gain = p_l * phi / den[:, None]
    e = y - phi[:, 0] * theta[:, 0] - phi[:, 1] * theta[:, 1]
    th_new = theta + gain * e[:, None]
    # P_i (1 - L_i phi_i) / lambda_i with 1 - L_i phi_i = (den - a_i)/den, written without the cancellation
    p_new = p_l * (den[:, None] - a) / den[:, None]
    return th_new, np.minimum(p_new, p_max)


def _vh_step(config: VahidiConfig, state: VahidiState, phi: Any, y: Any) -> tuple[VahidiState, FloatArray]:
    if not isinstance(state, VahidiState):
        raise DataError(f"state is a {type(state).__name__}: must be a VahidiState")
    s = state.theta_hat.shape[0]
    phi_a, y_a, _ = _check_sample(2, s, phi, y)
    inv_lam = 1.0 / np.array([config.forgetting_mass, config.forgetting_grade])
    theta, p = _vh_update(state.theta_hat, state.p_diag, phi_a, y_a, inv_lam, config.p_max_vector)
    return VahidiState(theta, p), theta.copy()


def _vh_run(config: VahidiConfig, phi: Any, y: Any) -> RlsResult:
    phi_a, y_a, _ = _check_record(2, phi, y)
    s, t, _ = phi_a.shape
    st = _vh_init_state(config, s)
    inv_lam = 1.0 / np.array([config.forgetting_mass, config.forgetting_grade])
    p_max = config.p_max_vector
    theta_out = np.empty((t, s, 2))
    p_diag_out = np.empty((t, s, 2))
    theta, p = st.theta_hat, st.p_diag
    # time-major copies make each sample one contiguous read
    phi_t = np.ascontiguousarray(phi_a.transpose(1, 0, 2))
    y_t = np.ascontiguousarray(y_a.T)
    for k in range(t):
        theta, p = _vh_update(theta, p, phi_t[k], y_t[k], inv_lam, p_max)
        theta_out[k] = theta
        p_diag_out[k] = p
    p_cov = np.zeros((s, t, 2, 2))
    p_cov[..., 0, 0], p_cov[..., 1, 1] = p_diag_out[..., 0].T, p_diag_out[..., 1].T
    return _result(np.ascontiguousarray(theta_out.transpose(1, 0, 2)), p_cov, False, config.mass_range)


# ===========================================================================
# Variant objects and generic dispatch
# ===========================================================================


@dataclass(frozen=True)
class _Variant:
    name: str
    config_type: type
    _init: Any
    _step: Any
    _run: Any

    def _check(self, config: Any) -> None:
        if not isinstance(config, self.config_type):
            raise ConfigError(
                f"config is a {type(config).__name__}: the {self.name} variant takes a {self.config_type.__name__}"
            )

    def init_state(self, config: Any, n_scenarios: int) -> Any:
        self._check(config)
        return self._init(config, n_scenarios)

    def step(self, config: Any, state: Any, phi: FloatArray, y: FloatArray) -> tuple[Any, FloatArray]:
        self._check(config)
        return self._step(config, state, phi, y)

    def run(self, config: Any, phi: FloatArray, y: FloatArray) -> RlsResult:
        self._check(config)
        return self._run(config, phi, y)


SLIDING_WINDOW = _Variant("sliding_window", SlidingWindowConfig, _sw_init_state, _sw_step, _sw_run)
CONSTANT_FORGETTING = _Variant("constant_forgetting", ConstantForgettingConfig, _cf_init_state, _cf_step, _cf_run)
EXPONENTIAL_RESETTING = _Variant("exponential_resetting", ExponentialResettingConfig, _er_init_state, _er_step, _er_run)
VAHIDI_TWO_FACTOR = _Variant("vahidi_two_factor", VahidiConfig, _vh_init_state, _vh_step, _vh_run)

_VARIANTS = {v.config_type: v for v in (SLIDING_WINDOW, CONSTANT_FORGETTING, EXPONENTIAL_RESETTING, VAHIDI_TWO_FACTOR)}


def variant_for(config: Any) -> _Variant:
    """The variant object that implements `config`'s type."""
    try:
        return _VARIANTS[type(config)]
    except KeyError:
        names = ", ".join(t.__name__ for t in _VARIANTS)
        raise ConfigError(f"config is a {type(config).__name__}: must be one of {names}") from None


def init_state(config: Any, n_scenarios: int) -> Any:
    """Initial state for `n_scenarios` parallel scenarios (theta0, P0 = R^-1)."""
    return variant_for(config).init_state(config, n_scenarios)


def step(config: Any, state: Any, phi: FloatArray, y: FloatArray) -> tuple[Any, FloatArray]:
    """One sample of all scenarios: phi (S,) or (S, n), y (S,) -> (new state, theta_hat)."""
    return variant_for(config).step(config, state, phi, y)


def run(config: Any, phi: FloatArray, y: FloatArray) -> RlsResult:
    """A whole record: phi (S, T) or (S, T, n), y (S, T) -> RlsResult."""
    return variant_for(config).run(config, phi, y)
