"""The outcome of a fit: `FitResult` (shaped like scipy's OptimizeResult), its integer `FitStatus`
and lambda from (alpha, beta*) under the paper's two conventions (Sect. 3 and Sect. 4).

lambda comes from (alpha, beta*) under a named convention:
  "sect4" (default, text of Fig. 7): beta = lam**(1 - alpha)  ->  lam = beta**(1/(1-alpha));
  "sect3" (Sect. 3):                 beta = lam**alpha        ->  lam = beta**(1/alpha).
Under "sect4" lam is undefined at alpha = 1 and ill-determined near it (its standard
error says how much); it is then None, with the reason in `message`.
"""
from dataclasses import dataclass, field
import enum
import math

import numpy as np

from .model import _predict

CONVENTIONS = ("sect4", "sect3")


class FitStatus(enum.IntEnum):
    """`FitResult.status`, an integer as scipy's: 0 the estimate is usable (success), > 0 the fit
    converged but the estimate is not usable (the reason), < 0 the optimiser or the solver gave up.
    `STATUS_MESSAGES` gives each one in words."""
    OK = 0
    NOT_USABLE = 1                 # a parameter at a bound that makes the estimate unusable
    ALPHA_NOT_IDENTIFIED = 2
    DOES_NOT_DESCRIBE_DATA = 3     # eq. (8) does not describe the data (`describes_data`)
    ARRESTED = 4                   # the record stops short of h_bed (`arrest_check`)
    FAILED = -1


#: the meaning of each `FitStatus` in words
STATUS_MESSAGES = {FitStatus.OK: "ok", FitStatus.NOT_USABLE: "not usable",
                   FitStatus.ALPHA_NOT_IDENTIFIED: "alpha not identified",
                   FitStatus.DOES_NOT_DESCRIBE_DATA: "does not describe the data",
                   FitStatus.ARRESTED: "arrested", FitStatus.FAILED: "failed"}


@dataclass(frozen=True)
class FitResult:
    """The fit of eq. (8), shaped like scipy.optimize.OptimizeResult: `x` (the fitted vector, in
    the order of `param_names`), `success`, an integer `status` (`FitStatus`, in words
    `STATUS_MESSAGES[status]`) with its `message`, `nfev`; then the parameters by name with their
    standard errors (None: fixed or undefined) and their `intervals`.

    alpha: order; beta: dimensionless beta* on t* = t/T (see `beta_T` for seconds);
    lam: lambda from (alpha, beta*) under `convention`; T: total emptying time (s);
    h_end: final height loss h*(T) (unit of the data, m for heights);
    rmse: root-mean-square residual (unit of the data). The regime: `classify(result)`.
    """
    #: True when the estimate is usable (status 0)
    success: bool
    #: `FitStatus`: 0 usable, > 0 converged but not usable, < 0 failed
    status: int
    #: scipy's termination text and the fit's `notes`, joined by "; "
    message: str
    #: model evaluations of the whole fit (starts, local fits, profiles)
    nfev: int
    alpha: float
    beta: float
    alpha_se: float
    beta_se: float
    #: {name: {"lo", "hi", "lo2", "hi2", "level", "level2", "method", "kind", "widened_by"}}:
    #: about 68 % ("lo", "hi") and 95 % intervals; kind: "linearised", "profile",
    #: "feldman-cousins" or "not identified"; widened_by: the parameters along whose profile
    #: path (or not-identified valley) it was widened; method: the same in words
    intervals: dict
    lam: "float | None"
    lam_se: "float | None"
    convention: str
    T: float
    h_end: float
    T_se: "float | None"
    h_end_se: "float | None"
    rmse: float
    n_points: int
    N: int
    partial: bool
    #: names of the fitted parameters, in the order of `x`, `cov` and the columns of `jac`
    param_names: tuple = ()
    #: fitted parameters that sit at a bound of the fit (e.g. ("T",)); see `bounds`
    at_bound: tuple = ()
    #: parameters the data do not determine (near-collinear Jacobian): their se are inf
    not_identified: tuple = ()
    #: the record's loss stops well short of h_bed and stays (see `arrest_check`)
    arrested: bool = False
    #: model grid: "richardson N,2N,4N" (N -> inf, default) or "plain" (N given by the caller)
    grid: str = "plain"
    #: {name: estimated error of the estimate from the model grid} (same unit as the parameter)
    grid_error: dict = field(default_factory=dict)
    #: {name: (lower, upper)} bounds of the fitted parameters (None: unbounded)
    bounds: dict = field(default_factory=dict)
    #: the fit's notes (warnings, bounds, restarts), one string each (also in `message`)
    notes: tuple = ()
    #: False when the residuals are much larger and more structured than the noise they imply
    #: (`describes_data`): then success is False, status DOES_NOT_DESCRIBE_DATA and alpha is
    #: not a reading of the record
    describes_data: bool = True
    #: the misfit statistics behind `describes_data`: runs_z (Wald-Wolfowitz z of the residual
    #: signs), noise (the data's own noise, from neighbouring samples), rmse_over_noise
    misfit: dict = field(default_factory=dict)
    _cov: object = field(default=None, repr=False, compare=False)
    _jac: object = field(default=None, repr=False, compare=False)

    @property
    def x(self):
        """The fitted vector (ndarray, in the order of `param_names`), as scipy's `x`."""
        values = {"alpha": self.alpha, "beta": self.beta, "T": self.T, "h_end": self.h_end}
        return np.array([values[name] for name in self.param_names], dtype=float)

    @property
    def cov(self):
        """Linearised covariance of `param_names` (s**2 (J^T J)^-1), inf where not identified."""
        return self._cov

    @property
    def jac(self):
        """Jacobian d(model)/d(parameters) at the estimate, rows = data points."""
        return self._jac

    @property
    def beta_T(self):
        """Coefficient of eq. (8) on [0, T] in seconds: beta* / T**(2 alpha) (s**(-2 alpha))."""
        return self.beta / self.T ** (2.0 * self.alpha)

    def model(self, t):
        """Fitted height loss h*(t) at times t (s)."""
        return _predict(np.asarray(t, dtype=float), self.alpha, self.beta, self.T, self.h_end, self.N, {},
                        self.grid.startswith("richardson"))


def lam_from_beta(alpha, beta, convention="sect4"):
    """lambda from beta: "sect4" beta = lam**(1-alpha), "sect3" beta = lam**alpha.

    None when undefined (alpha = 1 under "sect4", beta = 0) or not representable as a float.
    """
    _check_convention(convention)
    expo = 1.0 - alpha if convention == "sect4" else alpha
    if expo <= 0.0 or beta <= 0.0:
        return None
    log_lam = math.log(beta) / expo
    return math.exp(log_lam) if abs(log_lam) < 700.0 else None   # else not representable


def _check_convention(convention):
    if convention not in CONVENTIONS:
        raise ValueError(f"convention must be one of {CONVENTIONS}; got convention={convention!r}")


def _lam_and_se(alpha, beta, cov, convention, notes):
    """(lam, lam_se) under `convention` by the delta method on log lam = log(beta) / expo;
    (None, None) with a note when lam is undefined."""
    lam = lam_from_beta(alpha, beta, convention)
    if lam is None:
        notes.append(f"lam undefined (or beyond 1e+-304) under convention {convention!r} "
                     f"at alpha={alpha:.9g}, beta={beta:.6g}")
        return None, None
    expo = 1.0 - alpha if convention == "sect4" else alpha
    dexpo = -1.0 if convention == "sect4" else 1.0
    grad = np.array([-math.log(beta) * dexpo / expo ** 2, 1.0 / (beta * expo)])
    with np.errstate(invalid="ignore"):
        var = float(grad @ cov[:2, :2] @ grad)
    lam_se = lam * math.sqrt(var) if math.isfinite(var) and var >= 0 else math.inf
    return lam, (lam_se if math.isfinite(lam_se) else math.inf)
