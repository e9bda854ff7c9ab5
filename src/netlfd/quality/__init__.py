"""netlfd.quality."""
