"""An XTF sidescan file as a rosbag2 bag (``sss-canonical import-xtf FILE.xtf -o BAG``).

The bag (MCAP, zstd) holds, per sonar ping, at the ping's time (header stamp and log time):

- ``/sss/raw``: ``sensor_msgs/msg/Image``, one display row (port far to near, then starboard
  near to far; XTF already stores port far to near) at the sonar's bit depth: ``mono16`` for
  2 bytes per sample, ``mono8`` for 1, ``32FC1`` for float samples, ``64FC1`` for 4-byte
  integers;
- ``/altitude``: ``sensor_msgs/msg/Range`` of ``SensorPrimaryAltitude``, stamped with the
  ping's time (so a bag played into the live node pairs each ping with its altitude under
  ``use_sim_time``). Pings whose altitude is 0 (the sonar's "unknown") are imported but carry
  no altitude message;
- ``/pose``: ``geometry_msgs/msg/PoseStamped`` of the ping's navigation record
  (docs/spec.md section 6.1: longitude / latitude to UTM in the first fix's zone, heading to
  grid north, roll and pitch as REP 103), its frame id the CRS (``EPSG:326zz``). Pings without
  a fix carry no pose message.

The bag's ``metadata.yaml`` records the sonar itself (``custom_data``, io.sonar_metadata): the
slant resolution and first sample range of the first ping, the beam geometry of the file
header where it gives one (tilt as ``depression_deg``, ``beam_width_deg``), the pose topic
where poses were written, and the sonar's name. ``replay``, ``evenness`` and
``sonar-altitude`` read them as defaults, so ``replay BAG`` gives the rows ``replay FILE.xtf``
gives (a truncated file's partial bag too). Beside the bag, ``BAG.params.yaml``
(``sss_canonical: ros__parameters:``) holds the same values and ``altitude_type: range``, for
the live node (``--params`` or the launch file's ``params_file``).

Bad pings (io.xtf: NaN, zero or negative slant range, no samples) are skipped and counted.

>>> params_path_for("survey/line_bag")
PosixPath('survey/line_bag.params.yaml')
>>> xtf_encoding(np.dtype("<u2")), xtf_encoding(np.dtype("<u4"))
('mono16', '64FC1')
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from sss_canonical_ros.core.pose import angles_to_quaternion
from sss_canonical_ros.errors import PingFormatError, SssCanonicalError, XtfError
from sss_canonical_ros.files import FileFormat, FileKind, check_output, write_whole
from sss_canonical_ros.io.bags import BagWriter
from sss_canonical_ros.io.navigation import UtmProjector, xtf_pose
from sss_canonical_ros.io.pings import ping_encoding, ping_image_fields
from sss_canonical_ros.io.sonar_metadata import SONAR_KEY, sonar_metadata_text
from sss_canonical_ros.io.survey import (
    DEFAULT_ALTITUDE_TOPIC,
    DEFAULT_PING_TOPIC,
    XTF_FRAME_ID,
    SurveySource,
    ns_to_seconds,
)
from sss_canonical_ros.io.xtf import XtfHeader, XtfPing, read_xtf, read_xtf_header

__all__ = ["PARAMETER_FILE", "POSE_TOPIC", "XtfImportSummary", "import_xtf", "params_path_for",
           "xtf_encoding"]

#: Where the XTF's navigation goes in the bag.
POSE_TOPIC = "/pose"
_MADE_BY = "# Made by sss-canonical import-xtf"
#: ``BAG.params.yaml``, as ``--overwrite`` knows one this package wrote (its first line).
PARAMETER_FILE = FileFormat(FileKind.TEXT, (_MADE_BY,), "parameter file of import-xtf")


@dataclass
class XtfImportSummary:
    """What an import wrote: counts, the slant ranges seen, the first bad ping's reason, the
    outputs and (once the file is done) the parameters the bag implies."""

    output: str
    params_file: str
    pings: int = 0
    altitudes: int = 0
    poses: int = 0
    bad: int = 0
    bad_detail: str = ""
    slant_ranges: set[float] = field(default_factory=set)
    params: dict[str, float | str] | None = None

    def lines(self) -> list[str]:
        """The summary as ``import-xtf`` prints it."""
        out = [f"pings   {self.pings} on {DEFAULT_PING_TOPIC}, {self.altitudes} altitudes on "
               f"{DEFAULT_ALTITUDE_TOPIC}, {self.poses} poses on {POSE_TOPIC}"]
        if self.bad:
            out.append(f"skipped {self.bad} bad pings (bad_message; the first: "
                       f"{self.bad_detail})")
        out.append(f"output  {self.output}")
        if self.params is not None:
            extra = "".join(f", {k} {v:g}" for k, v in self.params.items()
                            if k in ("depression_deg", "beam_width_deg"))
            out.append(f"params  {self.params_file} and the bag's metadata: slant_resolution "
                       f"{self.params['slant_resolution']:.6f} m{extra}")
        ranges = sorted(self.slant_ranges)
        if len(ranges) > 1:
            out.append(f"note    the slant range changes during the file "
                       f"({', '.join(map(str, ranges))} m); the parameter file holds the first "
                       "ping's")
        return out


def xtf_encoding(dtype: np.dtype) -> str:
    """The Image encoding of an XTF sample type; XtfError for one no ping encoding holds.

    4-byte integer samples go into ``64FC1`` (a float64 holds every uint32 exactly).
    """
    if np.dtype(dtype).kind == "u" and np.dtype(dtype).itemsize == 4:
        return "64FC1"
    try:
        return ping_encoding(dtype)
    except PingFormatError as e:
        raise XtfError(f"XTF {e}") from e


def params_path_for(bag: str | Path) -> Path:
    """``BAG.params.yaml`` beside the bag folder."""
    bag = Path(bag)
    return bag.with_name(bag.name + ".params.yaml")


class _Writer:
    """The pings of one XTF channel pair into an open bag, counted in the summary."""

    def __init__(self, bag: BagWriter, summary: XtfImportSummary) -> None:
        self.bag, self.summary = bag, summary
        self.first: XtfPing | None = None
        self.encoding = ""
        self.projector = UtmProjector()

    def add(self, ping: XtfPing) -> None:
        s, bag = self.summary, self.bag
        if not ping.ok:  # skipped and counted; the pings after it are imported
            s.bad += 1
            s.bad_detail = s.bad_detail or ping.bad
            return
        if self.first is None:
            self.first, self.encoding = ping, xtf_encoding(ping.row.dtype)
        t = ping.stamp_ns
        bag.write_image(DEFAULT_PING_TOPIC, t, t, XTF_FRAME_ID,
                        ping_image_fields(ping.row, self.encoding))
        if np.isfinite(ping.altitude):
            _write_range(bag, t, ping.altitude)
            s.altitudes += 1
        pose = xtf_pose(ping, self.projector, ns_to_seconds(t))
        if pose is not None:
            q = tuple(float(c) for c in angles_to_quaternion(
                pose.heading_deg, pose.roll_deg, pose.pitch_deg))
            bag.write_pose_stamped(POSE_TOPIC, t, t, pose.crs, pose.x, pose.y, q)
            s.poses += 1
        s.pings += 1
        s.slant_ranges.add(round(ping.slant_range, 6))

    def sonar(self, header: XtfHeader, pair: int, name: str) -> dict[str, float | str]:
        """What the bag records of its sonar (the first ping's, the header's geometry)."""
        assert self.first is not None
        geometry = header.geometry(pair) if 0 <= pair < len(header.pairs) else {}
        sonar: dict[str, float | str] = {
            "slant_resolution": float(self.first.slant_resolution),
            "first_sample_range": float(self.first.first_sample_range), **geometry}
        if self.summary.poses:
            sonar.update(pose_topic=POSE_TOPIC, pose_type="pose_stamped")
        self.bag.set_custom_data(SONAR_KEY, sonar_metadata_text(
            sonar, header.sonar_name, f"XTF file header of {name}"))
        return sonar


def import_xtf(
    source: SurveySource | str | Path,
    output: str | Path,
    *,
    overwrite: bool = False,
    progress: Callable[[int, int | None], None] | None = None,
) -> XtfImportSummary:
    """Import the XTF file of ``source`` (its channel pair ``xtf_pair``) into the new bag
    ``output`` and ``BAG.params.yaml`` beside it; returns what was written.

    On a truncated or corrupt file the pings read before the fault are written (a valid bag)
    and the XtfError is raised with the summary in its ``summary`` attribute.
    ``progress(pings written, None)`` is called after each ping.
    """
    source = SurveySource.of(source)
    xtf, output = source.path, Path(output)
    params_path = params_path_for(output)
    if not xtf.is_file():
        raise XtfError(f"{xtf} does not exist or is not a file")
    if output.resolve() == xtf.resolve() or params_path.resolve() == xtf.resolve():
        raise SssCanonicalError(f"{output} would overwrite the input {xtf}; choose another")
    check_output(params_path, overwrite, PARAMETER_FILE)
    summary = XtfImportSummary(output=str(output), params_file=str(params_path))
    header = read_xtf_header(xtf)
    sonar: dict[str, float | str] = {}
    with BagWriter(output, overwrite=overwrite) as bag:
        writer = _Writer(bag, summary)
        try:
            for ping in read_xtf(xtf, pair=source.xtf_pair):
                writer.add(ping)
                if progress is not None and ping.ok:
                    progress(summary.pings, None)
        except XtfError as e:
            e.summary = summary
            raise
        finally:
            if writer.first is not None:  # the bag describes its sonar, a partial one too
                sonar = writer.sonar(header, source.xtf_pair, xtf.name)
    first = writer.first
    if first is None:
        raise XtfError(f"{xtf} holds no sidescan pings")
    summary.params = {**sonar, "altitude_type": "range"}
    text = (
        f"{_MADE_BY} from {xtf.name}: slant range "
        f"{first.slant_range:.4f} m / {first.n_samples} samples per channel.\n"
        + yaml.safe_dump({"sss_canonical": {"ros__parameters": summary.params}}, sort_keys=False)
    )
    write_whole(params_path, lambda f: f.write(text), PARAMETER_FILE, overwrite, text=True)
    return summary


def _write_range(bag: BagWriter, stamp_ns: int, altitude: float) -> None:
    """A ``sensor_msgs/msg/Range`` at the ping's time (bounds 0: not stated by the file)."""
    msg = bag.make("sensor_msgs/msg/Range", header=bag.header(stamp_ns, XTF_FRAME_ID),
                   radiation_type=0, field_of_view=0.0, min_range=0.0, max_range=0.0,
                   range=float(altitude), variance=0.0)  # Jazzy: 0 = not known
    bag.write(DEFAULT_ALTITUDE_TOPIC, "sensor_msgs/msg/Range", msg, stamp_ns)
