"""fracosc: the fractional oscillator of eq. (8) (Leszczynski et al.), solved exactly as the
discrete scheme eq. (16)-(18), fitted to silo discharge records, and read as a flow regime.

    from fracosc import solve, fit, classify
    t, h = solve(alpha=0.9, beta=2.0, N=1000, T=1.0, h_end=1.0)
    res = fit(t_s, h_bed - h_m)          # alpha, beta, lam with standard errors
    classify(res.alpha)                  # "mass flow" / "irregular flow" / "blocked"

Pure numpy/scipy; see fracosc/README.md.
"""
from .fitting import CONVENTIONS, STATUS_MESSAGES, FitResult, FitStatus, arrest_check, describes_data, fit, lam_from_beta
from .regime import BLOCKED_MAX, MASS_FLOW_MIN, Regime, classify
from .scheme import SolveInfo, SolveResult, SolveWarning, solve, solve_info

__version__ = "0.1.0"
__all__ = ["solve", "solve_info", "SolveInfo", "SolveResult", "SolveWarning", "fit", "FitResult", "FitStatus", "STATUS_MESSAGES", "arrest_check", "describes_data", "lam_from_beta",
           "CONVENTIONS",
           "classify", "Regime", "MASS_FLOW_MIN", "BLOCKED_MAX"]
