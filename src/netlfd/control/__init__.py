"""netlfd.control."""
