"""netlfd.plots."""
