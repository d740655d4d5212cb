"""rosbag2 bags in MCAP storage: writing them crash-safe, reading them, recovering them.

A bag is what ``ros2 bag record -s mcap`` writes: a directory holding
``metadata.yaml`` and one ``.mcap`` file whose channels carry the topic, the
serialized (CDR) messages, the message definition and the offered QoS profiles.
The files are written by ``rosbags`` and read back with it; a bag whose writer was
killed is read record by record with ``mcap``'s stream reader.

Message definitions come from the ``.msg`` files of the installed interface
packages (``share/<package>/msg``), so a bag describes exactly the types that were
on the wire; a type no installed package defines (``tf2_msgs/msg/TFMessage`` of the
``/tf`` the recorder writes, :mod:`formation_tools.tf_bag`) takes rosbags' own
Jazzy definition. Nothing here imports rclpy or ROS message types.
"""

import functools
import shutil
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import (CompressionFormat, CompressionMode, Reader, ReaderError,
                             StoragePlugin, Writer, WriterError)
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype

from formation_common import names
from formation_tools.interfaces import InterfaceError, definition_path

#: Topics on which the recorder stores what a bag needs to be analysed alone.
SCENARIO_TOPIC = names.TRIAL_SCENARIO.name
PROVENANCE_TOPIC = names.TRIAL_PROVENANCE.name
STRING_TYPE = names.TRIAL_SCENARIO.type

#: rosbag2 metadata version that Jazzy writes.
BAG_VERSION = 9


class BagError(Exception):
    """A path that is not a readable bag, or a bag that cannot be written."""


def add_types(store, msgtypes):
    """Register ``msgtypes`` (``'nav_msgs/msg/Odometry'``, ...) and every type they use in
    the rosbags typestore ``store``, from the installed definitions.

    Raises
    ------
    BagError
        For a type whose ``.msg`` file no installed package provides.
    """
    found = {}
    pending = list(msgtypes)
    while pending:
        name = pending.pop()
        if name in found or name in store.fielddefs:
            continue
        types = _definitions(name)
        found.update(types)
        for _, fields in types.values():
            pending.extend(_used_types(fields))
    if found:
        store.register(found)


def _definitions(name):
    """``{name: definition}`` of one type: from its installed ``.msg`` file, else
    (a type this machine lacks, tf2_msgs in the venv) rosbags' own Jazzy one."""
    try:
        return get_types_from_msg(_msg_text(name), name)
    except BagError:
        jazzy = _jazzy_store()
        if name not in jazzy.fielddefs:
            raise
        return {name: jazzy.fielddefs[name]}


@functools.cache
def _jazzy_store():
    return get_typestore(Stores.ROS2_JAZZY)


def _msg_text(name):
    try:
        return definition_path(name).read_text(encoding='utf-8')
    except InterfaceError as err:
        raise BagError(f'no installed definition of {name}: {err}') from None


def _used_types(fields):
    used = []
    for _, (nodetype, detail) in fields:
        while nodetype in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            (nodetype, detail), _ = detail
        if nodetype == Nodetype.NAME:
            used.append(detail)
    return used


@dataclass(frozen=True)
class QosSettings:
    """The QoS of an endpoint, in the words rosbag2's metadata uses.

    ``reliability`` and ``durability`` are ``'reliable'``/``'best_effort'`` and
    ``'transient_local'``/``'volatile'``; ``depth`` is the KEEP_LAST depth (0 for
    KEEP_ALL).
    """

    reliability: str
    durability: str
    depth: int

    def to_rosbags(self):
        """This profile as a rosbags :class:`~rosbags.interfaces.Qos`."""
        infinite = QosTime(sec=0x7FFFFFFF, nsec=0xFFFFFFFF)
        return Qos(
            history=QosHistory.KEEP_LAST if self.depth else QosHistory.KEEP_ALL,
            depth=self.depth,
            reliability=QosReliability[self.reliability.upper()],
            durability=QosDurability[self.durability.upper()],
            deadline=infinite, lifespan=infinite, liveliness=QosLiveliness.AUTOMATIC,
            liveliness_lease_duration=infinite, avoid_ros_namespace_conventions=False)


class BagWriter:
    """A rosbag2 bag in MCAP storage, written so that a killed writer loses little.

    rosbags' MCAP writer keeps messages in memory until a chunk reaches 1 MiB and
    writes the index and ``metadata.yaml`` only when closed; a writer killed before
    that leaves nothing readable of the last chunk. :meth:`flush` closes the
    pending chunk and hands it to the operating system, so calling it every
    second or so bounds what a SIGKILL loses to that interval (:func:`recover`
    turns such a bag into a complete one).

    Parameters
    ----------
    path : str or Path
        Bag directory to create; it must not exist.
    """

    def __init__(self, path):
        self.path = Path(path)
        self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        # zstd inside the MCAP chunks (rosbag2's own MCAP writer does the same with its
        # default storage preset): record arrays of float64 shrink about fourfold, and
        # every MCAP reader decompresses chunks itself.
        self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._store = get_typestore(Stores.EMPTY)
        self._connections = {}
        try:
            self._writer.open()
        except WriterError as err:
            raise BagError(str(err)) from None
        self._pending = False

    def add_topic(self, topic, msgtype, qos_profiles=(), msgdef=None, type_hash=None):
        """Declare ``topic`` of ``msgtype`` with its offered QoS (:class:`QosSettings` or
        rosbags ``Qos``); ``msgdef`` and ``type_hash`` are taken from the installed
        definitions unless given. Declaring a topic twice is a no-op."""
        if topic in self._connections:
            return
        profiles = [q.to_rosbags() if isinstance(q, QosSettings) else q for q in qos_profiles]
        if msgdef is None or type_hash is None:
            add_types(self._store, [msgtype])
            conn = self._writer.add_connection(topic, msgtype, typestore=self._store,
                                               offered_qos_profiles=profiles)
        else:
            conn = self._writer.add_connection(topic, msgtype, msgdef=msgdef, rihs01=type_hash,
                                               offered_qos_profiles=profiles)
        self._connections[topic] = conn
        self._pending = True

    def has_topic(self, topic):
        """Whether ``topic`` was declared."""
        return topic in self._connections

    def write(self, topic, timestamp_ns, data):
        """Append one serialized message of a declared topic, stamped ``timestamp_ns``."""
        self._writer.write(self._connections[topic], timestamp_ns, data)
        self._pending = True

    def write_text(self, topic, timestamp_ns, text, qos_profiles=()):
        """Append a ``std_msgs/String`` holding ``text`` (declaring ``topic`` if needed)."""
        self.add_topic(topic, STRING_TYPE, qos_profiles)
        message = self._store.types[STRING_TYPE](data=text)
        self.write(topic, timestamp_ns, self._store.serialize_cdr(message, STRING_TYPE))

    def set_custom_data(self, key, value):
        """A string stored under ``custom_data`` in ``metadata.yaml``."""
        self._writer.set_custom_data(key, value)

    def flush(self):
        """Write everything appended so far to the file as a complete chunk."""
        storage = self._writer.storage
        if self._pending and storage is not None:
            # close_chunk and the file object are rosbags' own, not private API;
            # its writer offers no chunk-size option to do this for us.
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
            self._pending = False

    def close(self):
        """Finish the file (index, summary) and write ``metadata.yaml``."""
        if self._writer.storage is not None:
            self._writer.close()


@dataclass
class BagContents:
    """What a readable bag holds.

    Attributes
    ----------
    path : Path
    topics : dict
        ``{topic: (msgtype, message count)}``.
    start_ns, end_ns : int
        Receive times of the first and last message [ns].
    texts : dict
        ``{topic: text}`` of the first message of :data:`SCENARIO_TOPIC` and
        :data:`PROVENANCE_TOPIC`, where present.
    """

    path: Path
    topics: dict
    start_ns: int
    end_ns: int
    texts: dict


def open_bag(path):
    """A rosbags :class:`~rosbags.rosbag2.Reader`, open, for a bag directory or ``.mcap`` file.

    Raises
    ------
    BagError
        With one line saying why ``path`` is not a readable bag (missing, empty,
        truncated, not MCAP, no messages).
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such file or directory')
    if path.is_dir() and not (path / 'metadata.yaml').exists():
        files = sorted(path.glob('*.mcap'))
        if len(files) != 1:
            raise BagError(f'{path}: not a bag (no metadata.yaml and {len(files)} .mcap files)')
        raise BagError(f'{path}: no metadata.yaml, the recorder did not finish; '
                       f'run `recover {path}` first')
    if path.is_file() and path.stat().st_size == 0:
        raise BagError(f'{path}: empty file')
    if path.is_file() and path.suffix != '.mcap':
        raise BagError(f'{path}: not a bag (expected a bag directory or an .mcap file)')
    try:
        reader = Reader(path)
        reader.open()
    except ReaderError as err:
        if 'end magic' in str(err):
            raise BagError(f'{path}: the MCAP file is cut short (recorder killed, or an '
                           f'incomplete copy); run `recover {path}` to keep what is complete') \
                from None
        raise BagError(f'{path}: not a readable bag: {_first_line(err)}') from None
    except (OSError, ValueError, KeyError, IndexError, yaml.YAMLError) as err:
        raise BagError(f'{path}: not a readable bag: {_first_line(err)}') from None
    except Exception as err:  # noqa: BLE001 - a damaged file may fail anywhere in the parser
        raise BagError(f'{path}: not a readable bag: {type(err).__name__}: {_first_line(err)}') \
            from None
    return reader


def bag_contents(path):
    """:class:`BagContents` of the bag at ``path``.

    Raises
    ------
    BagError
        As :func:`open_bag`, or when the messages cannot be read to the end.
    """
    reader = open_bag(path)
    store = get_typestore(Stores.EMPTY)
    add_types(store, [STRING_TYPE])
    try:
        topics = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        texts = {}
        wanted = [c for c in reader.connections if c.topic in (SCENARIO_TOPIC, PROVENANCE_TOPIC)]
        for conn, _, data in _guarded(reader.messages(connections=wanted), path):
            if conn.topic not in texts:
                texts[conn.topic] = store.deserialize_cdr(data, STRING_TYPE).data
        return BagContents(Path(path), topics, reader.start_time, reader.end_time, texts)
    finally:
        reader.close()


def read_messages(path, topics=None):
    """``(topic, msgtype, receive time [ns], CDR bytes)`` of a bag, in time order.

    Parameters
    ----------
    path : str or Path
    topics : collection of str, optional
        Only these topics (default: all).

    Raises
    ------
    BagError
        As :func:`open_bag`, or for a message that cannot be read.
    """
    reader = open_bag(path)
    try:
        wanted = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, timestamp, data in _guarded(reader.messages(connections=wanted), path):
            yield conn.topic, conn.msgtype, timestamp, bytes(data)
    finally:
        reader.close()


def offered_qos(path):
    """``{topic: [rosbags Qos]}`` recorded in a bag."""
    reader = open_bag(path)
    try:
        return {c.topic: list(c.ext.offered_qos_profiles) for c in reader.connections}
    finally:
        reader.close()


def _guarded(messages, path):
    try:
        yield from messages
    except (ReaderError, OSError, ValueError, KeyError, IndexError) as err:
        raise BagError(f'{path}: damaged bag: {_first_line(err)}') from None


def _first_line(err):
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


@dataclass
class Recovered:
    """What :func:`recover` found: messages per topic, and whether the file ended cleanly."""

    counts: dict
    complete: bool
    error: str | None


def recover(source, destination):
    """Rewrite the MCAP file of an unfinished bag into a complete bag.

    Reads ``source`` (a bag directory or its ``.mcap`` file) record by record up to
    the first record that is cut off or damaged, and writes every message read
    so far, with its channel's type, definition and offered QoS, to a new bag
    ``destination`` (index, summary and ``metadata.yaml`` included).

    Parameters
    ----------
    source : str or Path
    destination : str or Path
        Bag directory to create; it must not exist.

    Returns
    -------
    Recovered

    Raises
    ------
    BagError
        If ``source`` holds no MCAP file, does not start like one, or
        ``destination`` exists.
    """
    source = Path(source)
    if source.is_dir():
        files = sorted(source.glob('*.mcap'))
        if len(files) != 1:
            raise BagError(f'{source}: expected one .mcap file, found {len(files)}')
        source = files[0]
    if not source.is_file():
        raise BagError(f'{source}: no such file')
    if Path(destination).exists():
        raise BagError(f'{destination} exists already')
    schemas, channels, counts, texts = {}, {}, {}, {}
    complete, error = False, None
    writer = None
    try:
        with open(source, 'rb') as stream:
            records = StreamReader(stream, record_size_limit=1 << 30).records
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    complete = True
                    break
                except (McapError, EOFError, ValueError, OSError, IndexError) as err:
                    error = _first_line(err) or type(err).__name__
                    if writer is None and not schemas and not channels:
                        raise BagError(f'{source}: not an MCAP file: {error}') from None
                    break
                if writer is None:
                    writer = BagWriter(destination)
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel) and record.schema_id in schemas:
                    channels[record.id] = record
                    writer.add_topic(record.topic, schemas[record.schema_id].name,
                                     _channel_qos(record))
                elif isinstance(record, Message) and record.channel_id in channels:
                    channel = channels[record.channel_id]
                    writer.write(channel.topic, record.log_time, record.data)
                    if channel.topic in (SCENARIO_TOPIC, PROVENANCE_TOPIC):
                        texts.setdefault(channel.topic, record.data)
                    counts[channel.topic] = counts.get(channel.topic, 0) + 1
    except Exception:
        if writer is not None:
            writer.close()
            shutil.rmtree(destination, ignore_errors=True)
        raise
    if writer is None:
        raise BagError(f'{source}: empty file')
    writer.set_custom_data('recovered_from', str(source))
    # As the recorder would have written them at close.
    store = get_typestore(Stores.EMPTY)
    add_types(store, [STRING_TYPE])
    for topic, key in ((SCENARIO_TOPIC, 'scenario'), (PROVENANCE_TOPIC, 'provenance')):
        if topic in texts:
            writer.set_custom_data(key, store.deserialize_cdr(texts[topic], STRING_TYPE).data)
    writer.close()
    return Recovered(counts, complete, error)


def _channel_qos(channel):
    text = channel.metadata.get('offered_qos_profiles', '')
    return parse_qos(text) if text else []

