"""cbet-pipeline: Conditional Behavior Transformers from uncurated play data."""

__version__ = "0.1.0"
