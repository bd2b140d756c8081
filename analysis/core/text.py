"""Formatting numbers and tables for the reports: one way to print a value that may be missing."""
import math

DASH = "-"                                          # the missing-value mark of the campaign reports
FIXED = tuple(f"{{:.{n}f}}" for n in range(7))      # FIXED[n]: n decimals
SIG3 = "{:.3g}"                                     # three significant digits


def num(x, fmt="{:.4g}", missing="n/a"):
    """`x` formatted by `fmt`; `missing` for None or a non-finite float."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return missing
    return fmt.format(x)


def pm(x, err, fmt="{:.4g}", missing="n/a"):
    """'x ± err' (err to 2 significant digits; 'x' alone without err)."""
    if x is None:
        return missing
    return fmt.format(x) + ("" if err is None else " ± " + "{:.2g}".format(err))


def table(header, rows):
    """A markdown table of `header` and `rows` (cells printed with str)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"
