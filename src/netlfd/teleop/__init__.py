"""netlfd.teleop."""
