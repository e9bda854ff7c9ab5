"""netlfd.online."""
