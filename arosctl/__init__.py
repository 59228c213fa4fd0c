"""arosctl: talk to Pioneer-family robots (AROS / P2OS / ARCOS wire protocol) and their simulators."""

__version__ = "0.1.0"
