"""settlecheck: pier-settlement safety threshold of high-speed railway bridges.

Train-track-bridge coupled vertical dynamics (Chen, Zhai, Cai et al., Sci China Tech Sci 58(2), 2015),
code-limit rules, critical settlement and compliance report.
"""

__version__ = "0.1.0"
MODEL_VERSION = "vertical-1"
"""Bumped whenever a change alters numbers; part of every cache key."""
