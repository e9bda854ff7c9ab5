"""netlfd.models."""
