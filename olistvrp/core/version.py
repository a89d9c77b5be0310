"""The package version, in a leaf module: every stage that records it imports this, never the package root
(which is the facade over every stage)."""

__version__ = "0.4.0"
