"""netlfd.studies."""
