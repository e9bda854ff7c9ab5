"""netlfd.envs."""
