"""Reading runs back: bags, plots, the figures and their summary."""
