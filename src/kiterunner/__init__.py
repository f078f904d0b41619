"""kiterunner: the KiteRunner language-driven navigation policy and the simulated parks it is tested in."""

__version__ = "0.1.0"
