"""matplotlib without a display, and how the paper's and the bags' figures are saved."""

DPI = 120


def pyplot():
    """Return matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def save(fig, path, dpi=DPI):
    """Lay a figure out tightly, write it as a PNG at `dpi` and close it."""
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
