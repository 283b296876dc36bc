"""MCAP recording of ROS 2 messages, readable by ROS 2 tools (`ros2 bag`, Foxglove, mcap-ros2).

Messages are serialised to CDR by rclpy (the same bytes as on the wire); each topic's schema is
the type's full ROS 2 message definition (``ros2msg``: the type's .msg text followed by that of
every type it uses), built from the .msg files installed in each package's share folder. The file
is written as ``<path>.part`` and renamed to ``<path>`` once finished, so a complete file is
never confused with an interrupted one.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import CompressionType, Writer
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message

_PRIMITIVES = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
}
_SEPARATOR = "=" * 80
_ARRAY = re.compile(r"(\[[^\]]*\]|<=\d+)+$")


def type_name(msg_type: type) -> str:
    """ROS 2 name of a message class, e.g. "geometry_msgs/msg/PointStamped"."""
    package = msg_type.__module__.split(".")[0]
    return f"{package}/msg/{msg_type.__name__}"


def _msg_text(package: str, name: str) -> str:
    path = Path(get_package_share_directory(package)) / "msg" / f"{name}.msg"
    return path.read_text()


def _dependencies(package: str, text: str) -> list[tuple[str, str]]:
    """(package, type) of each non-primitive field type of a .msg text, in order."""
    found = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        base = _ARRAY.sub("", line.split(None, 1)[0])
        if base in _PRIMITIVES:
            continue  # constants are always of primitive types, so they end here too
        parts = base.split("/")
        found.append((parts[0], parts[-1]) if len(parts) > 1 else (package, base))
    return found


def message_definition(msg_type: type) -> str:
    """The ros2msg schema text of a message type with all the types it depends on."""
    package, _, name = type_name(msg_type).split("/")
    sections = [_msg_text(package, name).rstrip("\n")]
    seen = {(package, name)}
    pending = _dependencies(package, sections[0])
    while pending:
        dep = pending.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        text = _msg_text(*dep).rstrip("\n")
        sections.append(f"{_SEPARATOR}\nMSG: {dep[0]}/{dep[1]}\n{text}")
        pending.extend(_dependencies(dep[0], text))
    return "\n".join(sections) + "\n"


class McapRecorder:
    """Writes messages of registered topics to one MCAP file; `close` finishes and renames it."""

    def __init__(self, path: str | Path, topics: dict[str, type]) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._part = self.path.with_name(self.path.name + ".part")
        self._file = open(self._part, "wb")  # noqa: SIM115 (kept open until close())
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile=Profile.ROS2, library="airhockey_sim_bridge")
        self._channels: dict[str, int] = {}
        schemas: dict[type, int] = {}
        for topic, msg_type in topics.items():
            if msg_type not in schemas:
                schemas[msg_type] = self._writer.register_schema(
                    type_name(msg_type),
                    SchemaEncoding.ROS2,
                    message_definition(msg_type).encode(),
                )
            self._channels[topic] = self._writer.register_channel(
                topic, MessageEncoding.CDR, schemas[msg_type]
            )
        self.messages = 0
        self._closed = False

    def write(self, topic: str, msg: object, log_time_ns: int, publish_time_ns: int) -> None:
        self._writer.add_message(
            self._channels[topic],
            log_time=log_time_ns,
            data=serialize_message(msg),
            publish_time=publish_time_ns,
            sequence=self.messages,
        )
        self.messages += 1

    def close(self) -> Path:
        """Finish the file (summary and index) and move it to its final name."""
        if not self._closed:
            self._closed = True
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            os.replace(self._part, self.path)
        return self.path


def read_messages(path: str | Path) -> Iterator[tuple[str, int, object]]:
    """(topic, log time ns, message) of a recording in log-time order, decoded from its schemas.

    The decoder is mcap-ros2's, which knows nothing but the file: a check that the recording is
    self-describing. Messages come back as that decoder's objects (same field names as ROS).
    """
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            yield channel.topic, message.log_time, decoded
