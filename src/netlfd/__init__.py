"""netlfd: learning in-contact skills from network-degraded demonstrations with weighted HSMMs."""

__version__ = "0.1.0"
