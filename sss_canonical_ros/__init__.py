"""sss_canonical_ros: sidescan sonar pings to a canonical representation, live and offline.

The transform lives in :mod:`sss_canonical_ros.core` (numpy only); the ROS node, the replayer,
the importers and the evaluation tools are thin adapters around it.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
