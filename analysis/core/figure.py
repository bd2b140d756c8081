"""Figure saving for every study: matplotlib on the Agg backend, files written atomically with
reproducible bytes. The only core module that imports matplotlib (render modules import it)."""
import os
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402,F401  (the render modules' pyplot)


def save_figure(fig, figures_dir, name, exts=("png", "pdf"), dpi=150, png_metadata=None, bbox_inches="tight"):
    """Write `name`.png and `name`.pdf (or `exts`) atomically (a hidden temporary name, then a
    rename) and close the figure; return their paths. PDFs carry no date (reproducible bytes)."""
    figures_dir = Path(figures_dir)
    figures_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for ext in exts:
        final = figures_dir / f"{name}.{ext}"
        tmp = figures_dir / f".{name}.tmp.{ext}"
        metadata = {"CreationDate": None} if ext == "pdf" else png_metadata
        fig.savefig(tmp, format=ext, dpi=dpi, bbox_inches=bbox_inches, metadata=metadata)
        os.replace(tmp, final)
        written.append(final)
    plt.close(fig)
    return written


def note(ax, text, **kw):
    """A grey message in the middle of `ax` (a panel with nothing to draw)."""
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center",
            fontsize=9, color="0.3", wrap=True, **kw)
