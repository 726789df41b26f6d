"""Replay: a recorded survey through the node's core and altitude association.

INPUT (a rosbag2 folder with sqlite3 or MCAP storage, a bare ``.mcap``, or an ``.xtf``) is read
as a stream (:mod:`sss_canonical_ros.io.survey`); pings are transformed in chunks of
:data:`CHUNK` (core/chunks.py: same result as one by one, many times faster) and written to
OUTPUT, a new rosbag2 folder (MCAP, zstd) holding ``/sss/canonical`` with each input ping's
header and log time, and with ``--waterfall`` the ``/sss/waterfall`` frames the node would have
published (in bag time). ``--png``/``--png-raw`` draw the whole canonical/raw survey (newest
ping in row 0, as the node's waterfall), ``--npz`` saves the canonical array for SLAM and
learning users.

Memory stays flat whatever the input's size: messages are read one at a time, and the rows
``--png``/``--npz`` need are spooled to a temporary file beside that output, then read back
block by block: the PNG is encoded as it is drawn and the NPZ's rows are copied from the spool
(replay/outputs.py), so neither is ever held whole.

Bad input: a truncated or corrupt INPUT stops the replay with a one-line error (exit 1) after
everything read before the fault has been written; OUTPUT is then a valid bag, and the summary
says how far it got. INPUT is opened read-only. Existing outputs are refused unless
``--overwrite``.

Python API: :func:`replay` (the command without the command line), given how to read the
survey (:class:`sss_canonical_ros.io.survey.SurveySource`, or a plain path)::

    replay(SurveySource(path, params), output, npz="c.npz") -> ReplaySummary

The pings themselves, without the transform: :func:`sss_canonical_ros.io.survey.read_survey`;
the canonical rows in memory, chunk by chunk: :func:`sss_canonical_ros.io.canonical.
canonical_chunks`.
"""

from sss_canonical_ros.core.chunks import CHUNK
from sss_canonical_ros.replay.run import replay
from sss_canonical_ros.replay.summary import (
    CANONICAL_TOPIC,
    WATERFALL_TOPIC,
    ReplayIncomplete,
    ReplayInterrupted,
    ReplaySummary,
)

__all__ = [
    "CHUNK",
    "CANONICAL_TOPIC",
    "WATERFALL_TOPIC",
    "ReplayIncomplete",
    "ReplayInterrupted",
    "ReplaySummary",
    "replay",
]
