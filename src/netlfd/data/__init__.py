"""netlfd.data."""
