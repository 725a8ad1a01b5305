"""ROS 2 bags of an RGB-D robot (rosbag2 folder: ``metadata.yaml`` + ``.mcap``, CDR), without ROS.

Written and read with standard messages on the topics named in :class:`~rnr.config.BagsConfig`:

* colour ``sensor_msgs/msg/Image`` (``rgb8`` or ``bgr8``) or ``sensor_msgs/msg/CompressedImage`` (``jpeg``,
  as image_transport's ``compressed`` writes it; decoded with OpenCV), depth ``sensor_msgs/msg/Image``
  (``16UC1`` millimetres or ``32FC1`` metres), ``sensor_msgs/msg/CameraInfo`` (K) of the colour camera, and
  of the depth camera where depth has its own size (``depth_camera_info_topic``: same optical centre as
  colour, another resolution or intrinsics; the frame then carries both K);
* ``nav_msgs/msg/Odometry``: the wheel odometry's integrated planar pose of ``base_link`` in ``odom``, or, where a
  robot publishes it only as TF, the ``tf2_msgs/msg/TFMessage`` topic (``/tf``) whose ``cfg.odom_frame`` ->
  ``cfg.base_frame`` transforms carry it (each transform's own stamp);
* ``geometry_msgs/msg/PoseStamped``: reference camera-to-world poses (ORB-SLAM3's, in the paper);
* ``tf2_msgs/msg/TFMessage`` on ``/tf_static``: ``base_link`` -> the camera's optical frame (the mount).

Sensor time is ``header.stamp``.  Reading honours ``step`` (row padding), ``encoding`` and
``is_bigendian``, checks every image's size against its data before decoding (a crafted message
cannot make it allocate more than it holds), pairs colour, depth, odometry and pose messages whose
stamps are within ``cfg.max_sync_s`` of the colour image's, and turns every problem (truncated or
corrupt file, missing topic, a topic of another message type, an unknown encoding or compressed format,
bad message) into a :class:`~rnr.errors.DataError` naming the file, the topic and the message's position.
"""

from __future__ import annotations

import math
import shutil
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from rnr.config import BagsConfig
from rnr.errors import DataError
from rnr.io.atomic import atomic_dir

ODOM_FRAME, BASE_FRAME, CAMERA_FRAME, WORLD_FRAME = "odom", "base_link", "camera_rgb_optical_frame", "map"
_MAX_SIDE = 16384  # no image side beyond this is believed
# encoding -> (channels, numpy dtype (little-endian form), what it holds)
_ENCODINGS = {"rgb8": (3, "u1"), "bgr8": (3, "u1"), "16UC1": (1, "u2"), "mono16": (1, "u2"), "32FC1": (1, "f4")}
_COLOUR = ("rgb8", "bgr8")
_DEPTH = ("16UC1", "mono16", "32FC1")
JPEG = "jpeg"  # the colour "encoding" that writes sensor_msgs/CompressedImage
_JPEG_FORMAT = "rgb8; jpeg compressed bgr8"  # what image_transport's compressed plugin writes for rgb8 colour
IMAGE, COMPRESSED = "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
ODOMETRY, TF = "nav_msgs/msg/Odometry", "tf2_msgs/msg/TFMessage"
_TYPES = {"rgb": (IMAGE, COMPRESSED), "depth": (IMAGE,), "info": (CAMERA_INFO,), "dinfo": (CAMERA_INFO,),
          "odom": (ODOMETRY, TF), "pose": ("geometry_msgs/msg/PoseStamped",)}
"""The message types read on each topic."""


@dataclass
class BagFrame:
    """One synchronised RGB-D frame of a robot log.

    ``stamp_ns``: the colour image's sensor time (ns); ``rgb`` [H, W, 3] uint8; ``depth`` [Hd, Wd]
    float32 metres (0 = invalid); ``K`` [3, 3] of the colour camera; ``odometry`` (x, y, yaw) [3] of
    base_link in the odom frame (None when the bag has none); ``T_wc`` [4, 4] reference camera-to-world
    (None when absent); ``K_depth`` [3, 3] of the depth camera (same optical centre as colour), None when
    depth is registered to colour at its size (``K`` then holds for both).
    """

    stamp_ns: int
    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    odometry: np.ndarray | None = None
    T_wc: np.ndarray | None = None
    K_depth: np.ndarray | None = None


# --------------------------------------------------------------------------- rotations


def quaternion_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) [4] of a rotation matrix [3, 3] (w >= 0)."""
    R = np.asarray(R, np.float64)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + R[i, i] - R[j, j] - R[k, k], 1e-300))
        q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
        q[i], q[j], q[k] = 0.25 * s, (R[j, i] + R[i, j]) / s, (R[k, i] + R[i, k]) / s
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def matrix_from_quaternion(q) -> np.ndarray:
    """Rotation matrix [3, 3] of a quaternion (x, y, z, w) (normalised first)."""
    x, y, z, w = np.asarray(q, np.float64) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _planar_matrix(xya: np.ndarray) -> np.ndarray:
    """The 4 x 4 transform of a planar pose (x, y, yaw): yaw about z, z = 0."""
    c, s = math.cos(xya[2]), math.sin(xya[2])
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = xya[:2]
    return T


# --------------------------------------------------------------------------- writing


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


class _Messages:
    """Builders of the standard messages from numpy arrays."""

    def __init__(self):
        self.ts = _typestore()
        self.t = self.ts.types

    def header(self, stamp_ns: int, frame: str):
        return self.t["std_msgs/msg/Header"](stamp=self.t["builtin_interfaces/msg/Time"](
            sec=int(stamp_ns // 1_000_000_000), nanosec=int(stamp_ns % 1_000_000_000)), frame_id=frame)

    def pose(self, T: np.ndarray):
        q = quaternion_from_matrix(T[:3, :3])
        return self.t["geometry_msgs/msg/Pose"](
            position=self.t["geometry_msgs/msg/Point"](x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
            orientation=self.t["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))

    def image(self, stamp_ns: int, array: np.ndarray, encoding: str, padding: int, bigendian: bool):
        channels, dtype = _ENCODINGS[encoding]
        a = np.ascontiguousarray(array, np.dtype((">" if bigendian else "<") + dtype))
        h, w = a.shape[:2]
        row = a.reshape(h, -1).view(np.uint8)
        if padding:
            row = np.concatenate([row, np.zeros((h, padding), np.uint8)], axis=1)
        return self.t["sensor_msgs/msg/Image"](
            header=self.header(stamp_ns, CAMERA_FRAME), height=h, width=w, encoding=encoding,
            is_bigendian=int(bigendian), step=row.shape[1], data=np.ascontiguousarray(row).reshape(-1))

    def compressed(self, stamp_ns: int, rgb: np.ndarray, quality: int):
        ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
        if not ok:
            raise ValueError("write_jackal_bag: OpenCV could not encode a JPEG")
        return self.t[COMPRESSED](header=self.header(stamp_ns, CAMERA_FRAME), format=_JPEG_FORMAT,
                                  data=np.asarray(buf, np.uint8).reshape(-1))

    def camera_info(self, stamp_ns: int, K: np.ndarray, size: tuple[int, int]):
        P = np.zeros((3, 4))
        P[:, :3] = K
        roi = self.t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        return self.t["sensor_msgs/msg/CameraInfo"](
            header=self.header(stamp_ns, CAMERA_FRAME), height=size[1], width=size[0], distortion_model="plumb_bob",
            d=np.zeros(5), k=np.asarray(K, np.float64).reshape(-1), r=np.eye(3).reshape(-1), p=P.reshape(-1),
            binning_x=0, binning_y=0, roi=roi)

    def odometry(self, stamp_ns: int, xya: np.ndarray):
        T = _planar_matrix(xya)
        zero = self.t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        return self.t["nav_msgs/msg/Odometry"](
            header=self.header(stamp_ns, ODOM_FRAME), child_frame_id=BASE_FRAME,
            pose=self.t["geometry_msgs/msg/PoseWithCovariance"](pose=self.pose(T), covariance=np.zeros(36)),
            twist=self.t["geometry_msgs/msg/TwistWithCovariance"](
                twist=self.t["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=np.zeros(36)))

    def odometry_tf(self, stamp_ns: int, xya: np.ndarray, parent: str, child: str):
        """The odometry pose (x, y, yaw) as a TFMessage of one ``parent`` -> ``child`` transform."""
        return self.transforms(stamp_ns, _planar_matrix(xya), parent, child)

    def transforms(self, stamp_ns: int, T: np.ndarray, parent: str, child: str):
        tr = self.t["geometry_msgs/msg/Transform"](
            translation=self.t["geometry_msgs/msg/Vector3"](x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
            rotation=self.pose(T).orientation)
        stamped = self.t["geometry_msgs/msg/TransformStamped"](header=self.header(stamp_ns, parent),
                                                                child_frame_id=child, transform=tr)
        return self.t[TF](transforms=[stamped])

    def pose_stamped(self, stamp_ns: int, T_wc: np.ndarray):
        return self.t["geometry_msgs/msg/PoseStamped"](header=self.header(stamp_ns, WORLD_FRAME), pose=self.pose(T_wc))

    def tf_static(self, stamp_ns: int, T_base_camera: np.ndarray):
        return self.transforms(stamp_ns, T_base_camera, BASE_FRAME, CAMERA_FRAME)


def write_jackal_bag(path: Path | str, frames: Iterable[BagFrame], cfg: BagsConfig, *,
                     T_base_camera: np.ndarray | None = None, rgb_encoding: str = "rgb8",
                     depth_encoding: str = "16UC1", row_padding: int = 0, bigendian: bool = False,
                     jpeg_quality: int = 90, odometry_as: str = "odometry") -> dict:
    """Write ``frames`` as a rosbag2 folder ``path`` (MCAP storage, CDR; replaced whole, atomically).

    Every frame gives one colour, depth and CameraInfo message (a second CameraInfo, of the depth camera, on
    ``cfg.depth_camera_info_topic`` where the frame has ``K_depth``); odometry and reference poses where
    the frame has them; ``T_base_camera`` [4, 4] (the mount) goes once on the tf_static topic.
    ``rgb_encoding`` rgb8 / bgr8 (sensor_msgs/Image) or jpeg (sensor_msgs/CompressedImage at
    ``jpeg_quality``), ``depth_encoding`` 16UC1 (mm, rounded) / 32FC1 (m), ``row_padding`` bytes after each
    image row, ``bigendian`` byte order, ``odometry_as`` odometry (nav_msgs/Odometry) / tf (TFMessage of
    ``cfg.odom_frame`` -> ``cfg.base_frame`` on ``cfg.odom_topic``): the variants a real driver may produce.
    Returns ``{"frames", "bytes", "path"}``.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

    if rgb_encoding not in (*_COLOUR, JPEG) or depth_encoding not in ("16UC1", "32FC1"):
        raise ValueError(f"write_jackal_bag: unsupported encodings {rgb_encoding!r} / {depth_encoding!r}")
    if odometry_as not in ("odometry", "tf"):
        raise ValueError(f"write_jackal_bag: odometry_as is {odometry_as!r}, not odometry or tf")
    path = Path(path)
    m = _Messages()
    ts = m.ts
    count = 0
    with atomic_dir(path) as tmp:
        tmp.chmod(0o755)  # a bag folder readable like one ros2 bag record makes
        inner = tmp / path.name
        writer = Writer(inner, version=9, storage_plugin=StoragePlugin.MCAP)
        if cfg.compress:
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        writer.open()
        try:
            def conn(topic, typ):
                return writer.add_connection(topic, typ, typestore=ts)

            c_rgb = conn(cfg.rgb_topic, COMPRESSED if rgb_encoding == JPEG else IMAGE)
            c_depth = conn(cfg.depth_topic, IMAGE)
            c_info = conn(cfg.camera_info_topic, CAMERA_INFO)
            c_dinfo = None
            c_odom = conn(cfg.odom_topic, ODOMETRY if odometry_as == "odometry" else TF)
            c_pose = conn(cfg.pose_topic, "geometry_msgs/msg/PoseStamped")
            c_tf = conn(cfg.tf_static_topic, "tf2_msgs/msg/TFMessage")

            def put(c, stamp, msg):
                writer.write(c, stamp, ts.serialize_cdr(msg, c.msgtype))

            for f in frames:
                stamp = int(f.stamp_ns)
                if count == 0 and T_base_camera is not None:
                    put(c_tf, stamp, m.tf_static(stamp, np.asarray(T_base_camera, np.float64)))
                rgb = np.asarray(f.rgb, np.uint8)
                if rgb.ndim != 3 or rgb.shape[2] != 3:
                    raise ValueError(f"write_jackal_bag: frame {count} colour has shape {rgb.shape}, not [H, W, 3]")
                if rgb_encoding == JPEG:
                    put(c_rgb, stamp, m.compressed(stamp, rgb, jpeg_quality))
                else:
                    put(c_rgb, stamp, m.image(stamp, rgb if rgb_encoding == "rgb8" else rgb[..., ::-1], rgb_encoding,
                                              row_padding, False))
                d = np.asarray(f.depth, np.float32)
                if depth_encoding == "16UC1":
                    d = np.rint(np.clip(np.nan_to_num(d, nan=0.0, posinf=0.0), 0, 65.535) * 1000).astype(np.uint16)
                put(c_depth, stamp, m.image(stamp, d, depth_encoding, row_padding, bigendian))
                put(c_info, stamp, m.camera_info(stamp, f.K, (rgb.shape[1], rgb.shape[0])))
                if f.K_depth is not None:
                    if not cfg.depth_camera_info_topic:
                        raise ValueError("write_jackal_bag: a frame has its own depth camera (K_depth) but "
                                         "cfg.depth_camera_info_topic is ''")
                    c_dinfo = c_dinfo or conn(cfg.depth_camera_info_topic, CAMERA_INFO)
                    put(c_dinfo, stamp, m.camera_info(stamp, f.K_depth, (d.shape[1], d.shape[0])))
                if f.odometry is not None:
                    xya = np.asarray(f.odometry, np.float64)
                    put(c_odom, stamp, m.odometry(stamp, xya) if odometry_as == "odometry"
                        else m.odometry_tf(stamp, xya, cfg.odom_frame, cfg.base_frame))
                if f.T_wc is not None:
                    put(c_pose, stamp, m.pose_stamped(stamp, np.asarray(f.T_wc, np.float64)))
                count += 1
        finally:
            writer.close()
        for item in inner.iterdir():
            shutil.move(str(item), tmp / item.name)
        inner.rmdir()
    size = sum(p.stat().st_size for p in path.iterdir())
    return {"frames": count, "bytes": size, "path": str(path)}


# --------------------------------------------------------------------------- reading


def _stamp_from_cdr(raw: bytes) -> int:
    """``header.stamp`` (ns) of a CDR message starting with a std_msgs/Header, from its first 12 bytes."""
    if len(raw) < 12:
        raise ValueError(f"{len(raw)} bytes, too short for a header")
    fmt = "<iI" if raw[1] == 1 else ">iI"
    sec, nsec = struct.unpack_from(fmt, raw, 4)
    return sec * 1_000_000_000 + nsec


def decode_image(msg, kinds: tuple[str, ...], where: str) -> np.ndarray:
    """A sensor_msgs/Image as numpy: colour -> [H, W, 3] uint8 RGB, depth -> [H, W] float32 metres.

    ``kinds``: the encodings accepted on this topic; ``where`` names the topic and message for errors.
    The declared size is checked against the data before anything is allocated."""
    enc = str(msg.encoding)
    if enc not in kinds:
        raise DataError(f"{where}: encoding {enc!r}; expected one of {', '.join(kinds)}")
    channels, dtype = _ENCODINGS[enc]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    item = np.dtype(dtype).itemsize
    data = msg.data
    if not (0 < h <= _MAX_SIDE and 0 < w <= _MAX_SIDE):
        raise DataError(f"{where}: implausible image size {w}x{h}")
    if step < w * channels * item:
        raise DataError(f"{where}: step {step} is shorter than a row ({w} x {channels} x {item} bytes)")
    if len(data) < step * (h - 1) + w * channels * item:
        raise DataError(f"{where}: {len(data)} data bytes, a {w}x{h} {enc} image with step {step} needs "
                        f"{step * h}")
    buf = np.ascontiguousarray(np.asarray(data, np.uint8).reshape(-1))
    rows = np.lib.stride_tricks.as_strided(buf, (h, w * channels * item), (step, 1))
    big = bool(msg.is_bigendian) and item > 1
    a = np.ascontiguousarray(rows).view(np.dtype((">" if big else "<") + dtype)).reshape(h, w, channels)
    if enc in _COLOUR:
        return np.ascontiguousarray(a[..., ::-1] if enc == "bgr8" else a)
    if enc == "32FC1":
        d = a[..., 0].astype(np.float32)
        d[~np.isfinite(d) | (d < 0)] = 0
        return d
    return a[..., 0].astype(np.float32) / np.float32(1000)


def decode_compressed(msg, size: tuple[int, int], where: str) -> np.ndarray:
    """A sensor_msgs/CompressedImage of colour (``format`` jpeg, or image_transport's ``"<enc>; jpeg compressed
    bgr8"``) as [H, W, 3] uint8 RGB; it must be a whole JPEG of ``size`` (W, H: its CameraInfo's; 0 = unknown)."""
    fmt = str(msg.format)
    codec = fmt.split(";")[-1].strip().lower()
    if codec != JPEG and not codec.startswith("jpeg compressed"):
        raise DataError(f"{where}: compressed format {fmt!r}; only jpeg colour is read")
    data = np.asarray(msg.data, np.uint8).reshape(-1)
    if len(data) < 4 or data[0] != 0xFF or data[1] != 0xD8:
        raise DataError(f"{where}: not a JPEG image ({len(data)} bytes)")
    end = int(np.flatnonzero(data)[-1]) + 1  # trailing zero padding allowed
    if end < 4 or data[end - 2] != 0xFF or data[end - 1] != 0xD9:
        raise DataError(f"{where}: JPEG is truncated (no end-of-image marker)")
    try:
        bgr = cv2.imdecode(data, cv2.IMREAD_COLOR | cv2.IMREAD_IGNORE_ORIENTATION)
    except cv2.error as err:
        raise DataError(f"{where}: JPEG does not decode ({err})") from None
    if bgr is None:
        raise DataError(f"{where}: JPEG does not decode")
    if all(size) and (bgr.shape[1], bgr.shape[0]) != tuple(size):
        raise DataError(f"{where}: JPEG is {bgr.shape[1]}x{bgr.shape[0]}, its CameraInfo says {size[0]}x{size[1]}")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _open_reader(path: Path):
    """An opened rosbags AnyReader over a rosbag2 folder or a bare .mcap file."""
    from rosbags.highlevel import AnyReader

    if not path.exists():
        raise DataError(f"{path}: no such bag (a rosbag2 folder or an .mcap file)")
    try:
        reader = AnyReader([path], default_typestore=_typestore())
        reader.open()
    except Exception as err:  # rosbags raises its own errors, struct/zstd/lz4/yaml errors on damage
        raise DataError(f"{path}: not a readable rosbag2/MCAP bag ({type(err).__name__}: {err})") from None
    return reader


@dataclass
class _Topic:
    name: str
    connections: list
    stamps: list  # (stamp_ns, message index)


def _sync(ref: list[int], other: list[int], tol_ns: int) -> list[int | None]:
    """For each stamp of ``ref``, the index of the nearest stamp in sorted ``other`` within ``tol_ns``."""
    if not other:
        return [None] * len(ref)
    o = np.asarray(other, np.int64)
    out = []
    for s in ref:
        j = int(np.searchsorted(o, s))
        best = min((k for k in (j - 1, j) if 0 <= k < len(o)), key=lambda k: abs(int(o[k]) - s))
        out.append(best if abs(int(o[best]) - s) <= tol_ns else None)
    return out


def iter_jackal_bag(path: Path | str, cfg: BagsConfig, *, require_odometry: bool = True,
                    require_pose: bool = True) -> Iterator[BagFrame]:
    """Synchronised frames of a Jackal bag, in colour-stamp order (see :class:`BagFrame`).

    A colour image gives a frame when depth (and odometry, pose, when required) lie within
    ``cfg.max_sync_s`` of its stamp; K comes from the nearest CameraInfo.  Missing topics, damaged
    files and bad messages are DataErrors naming the file, topic and message position."""
    path = Path(path)
    reader = _open_reader(path)
    try:
        yield from _frames(reader, path, cfg, require_odometry, require_pose)
    finally:
        try:
            reader.close()
        except Exception:  # closing a damaged bag must not mask the error being raised
            pass


def read_jackal_bag(path: Path | str, cfg: BagsConfig, **kwargs) -> list[BagFrame]:
    """All frames of :func:`iter_jackal_bag` as a list."""
    return list(iter_jackal_bag(path, cfg, **kwargs))


def _frames(reader, path: Path, cfg: BagsConfig, require_odometry: bool, require_pose: bool) -> Iterator[BagFrame]:
    want = {"rgb": cfg.rgb_topic, "depth": cfg.depth_topic, "info": cfg.camera_info_topic, "odom": cfg.odom_topic,
            "pose": cfg.pose_topic}
    if cfg.depth_camera_info_topic and cfg.depth_camera_info_topic != cfg.camera_info_topic:
        want["dinfo"] = cfg.depth_camera_info_topic
    required = ["rgb", "depth", "info"] + ["dinfo"] * ("dinfo" in want) + ["odom"] * require_odometry \
        + ["pose"] * require_pose
    topics = {k: _Topic(t, [c for c in reader.connections if c.topic == t], []) for k, t in want.items()}
    present = sorted({c.topic for c in reader.connections})
    for k in required:
        if not topics[k].connections:
            raise DataError(f"{path}: topic {want[k]} is missing (the bag has: {', '.join(present) or 'none'}); "
                            f"name the right topics in params.yaml (bags, or real_bag.topics for replay_real_bag)")
    for k, t in topics.items():
        for c in t.connections:
            if c.msgtype not in _TYPES[k]:
                raise DataError(f"{path}: topic {t.name} carries {c.msgtype}; expected {' or '.join(_TYPES[k])}")
    by_conn = {id(c): k for k, t in topics.items() for c in t.connections}
    small: dict[str, list] = {k: [] for k in topics if k not in ("rgb", "depth")}

    def messages(conns):
        """(kind, message index on its topic, raw) of ``conns``, errors located."""
        counts = dict.fromkeys(topics, 0)
        last = "the start"
        it = reader.messages(connections=conns)
        while True:
            try:
                conn, _, raw = next(it)
            except StopIteration:
                return
            except Exception as err:
                raise DataError(f"{path}: damaged bag after {last} ({type(err).__name__}: {err})") from None
            k = by_conn[id(conn)]
            i = counts[k]
            counts[k] += 1
            last = f"message {i} of {topics[k].name}"
            yield k, i, conn, raw

    def decode(conn, raw, where):
        try:
            return reader.deserialize(raw, conn.msgtype)
        except Exception as err:
            raise DataError(f"{where}: cannot decode {conn.msgtype} ({type(err).__name__}: {err})") from None

    conns = [c for t in topics.values() for c in t.connections]
    tf_pairs: set[tuple[str, str]] = set()  # the (parent, child) frames seen on a TF odometry topic
    for k, i, conn, raw in messages(conns):  # pass 1: stamps of the images, the small messages decoded
        where = f"{path}: topic {topics[k].name} message {i}"
        if k in ("rgb", "depth"):
            try:
                topics[k].stamps.append((_stamp_from_cdr(bytes(raw[:12])), i))
            except (ValueError, struct.error) as err:
                raise DataError(f"{where}: {err}") from None
        elif conn.msgtype == TF:
            small[k].extend(_odometry_from_tf(decode(conn, raw, where), cfg, where, tf_pairs))
        else:
            msg = decode(conn, raw, where)
            small[k].append(_small(k, msg, where))
    if require_odometry and tf_pairs and not small["odom"]:
        raise DataError(f"{path}: topic {cfg.odom_topic} has no {cfg.odom_frame} -> {cfg.base_frame} transform (it "
                        f"has: {', '.join(f'{a} -> {b}' for a, b in sorted(tf_pairs))}); name the odometry's frames in "
                        f"odom_frame / base_frame (bags, or real_bag.topics)")
    for k in ("rgb", "depth"):
        topics[k].stamps.sort()
    for k in small:
        small[k].sort(key=lambda x: x[0])
    tol = int(round(cfg.max_sync_s * 1e9))
    ref = [s for s, _ in topics["rgb"].stamps]
    match = {k: _sync(ref, [s for s, _ in topics[k].stamps] if k == "depth" else [s for s, _ in small.get(k, [])],
                      2**62 if k in ("info", "dinfo") else tol) for k in ("depth", "odom", "pose", "info", "dinfo")}
    plan = {}  # rgb message index -> (frame number, depth message index)
    n = 0
    for j, (_, ri) in enumerate(topics["rgb"].stamps):
        if match["depth"][j] is None or match["info"][j] is None or ("dinfo" in want and match["dinfo"][j] is None):
            continue
        if (require_odometry and match["odom"][j] is None) or (require_pose and match["pose"][j] is None):
            continue
        plan[ri] = (n, j, topics["depth"].stamps[match["depth"][j]][1])
        n += 1
    if not plan:
        raise DataError(f"{path}: no colour image of {cfg.rgb_topic} has depth"
                        f"{', odometry' if require_odometry else ''}{', pose' if require_pose else ''} "
                        f"within {cfg.max_sync_s} s ({len(ref)} colour, {len(topics['depth'].stamps)} depth, "
                        f"{len(small['odom'])} odometry, {len(small['pose'])} pose messages)")
    depth_for = {}
    for ri, (_, _, di) in plan.items():
        depth_for.setdefault(di, []).append(ri)
    pending: dict[int, dict] = {}
    ready: dict[int, BagFrame] = {}
    next_out = 0
    image_conns = topics["rgb"].connections + topics["depth"].connections
    for k, i, conn, raw in messages(image_conns):  # pass 2: the images that make frames
        targets = [i] if k == "rgb" and i in plan else depth_for.get(i, []) if k == "depth" else []
        if not targets:
            continue
        where = f"{path}: topic {topics[k].name} message {i}"
        msg = decode(conn, raw, where)
        if conn.msgtype == COMPRESSED:
            image = decode_compressed(msg, small["info"][match["info"][plan[i][1]]][1][1], where)
        else:
            image = decode_image(msg, _COLOUR if k == "rgb" else _DEPTH, where)
        for ri in targets:
            slot = pending.setdefault(ri, {})
            slot[k] = image
            if len(slot) == 2:
                num, j, _ = plan[ri]
                near = {s: None if match[s][j] is None else small[s][match[s][j]][1] for s in small}
                ready[num] = _frame(slot["rgb"], slot["depth"], ref[j], near, want, where)
                del pending[ri]
        while next_out in ready:
            yield ready.pop(next_out)
            next_out += 1
    if next_out != n:
        raise DataError(f"{path}: {n - next_out} planned frames never completed (messages vanished on the second read)")


def _frame(rgb: np.ndarray, depth: np.ndarray, stamp: int, near: dict, want: dict[str, str], where: str) -> BagFrame:
    """One frame from its two images and the nearest small messages (``near``: kind -> value or None); the
    depth camera's K where the bag has a depth CameraInfo, whose size must be the depth image's."""
    (K, _), K_depth = near["info"], None
    if "dinfo" in want:
        K_depth, size = near["dinfo"]
        if all(size) and size != (depth.shape[1], depth.shape[0]):
            raise DataError(f"{where}: depth is {depth.shape[1]}x{depth.shape[0]}, its CameraInfo on "
                            f"{want['dinfo']} says {size[0]}x{size[1]}")
    elif rgb.shape[:2] != depth.shape:
        raise DataError(f"{where}: colour {rgb.shape[1]}x{rgb.shape[0]} and depth {depth.shape[1]}x{depth.shape[0]} "
                        f"differ: name the depth camera's CameraInfo topic in depth_camera_info_topic (bags, "
                        f"real_bag.topics; depth with colour's optical centre at another resolution), or register "
                        f"depth to colour first")
    return BagFrame(stamp, rgb, depth, K, near["odom"], near["pose"], K_depth)


def _small(kind: str, msg, where: str) -> tuple[int, np.ndarray | tuple[np.ndarray, tuple[int, int]]]:
    """(stamp ns, (K [3, 3], (W, H)) | odometry (x, y, yaw) [3] | T_wc [4, 4]) of a CameraInfo, Odometry or
    PoseStamped."""
    try:
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        if kind in ("info", "dinfo"):
            K = np.asarray(msg.k, np.float64).reshape(3, 3)
            if not (np.isfinite(K).all() and K[0, 0] > 0 and K[1, 1] > 0):
                raise ValueError(f"implausible K {K.tolist()}")
            return stamp, (K, (int(msg.width), int(msg.height)))
        pose = msg.pose.pose if kind == "odom" else msg.pose
        t, R = _rigid(pose.position, pose.orientation, "position")
        if kind == "odom":
            return stamp, _planar(t, R)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, t
        return stamp, T
    except (AttributeError, TypeError, ValueError) as err:
        raise DataError(f"{where}: {err}") from None


def _rigid(position, orientation, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(t [3], R [3, 3]) of a message's point / vector and quaternion; ValueError when either is non-finite or the
    quaternion is zero (``what`` names the translation in the message)."""
    q = np.array([orientation.x, orientation.y, orientation.z, orientation.w], np.float64)
    t = np.array([position.x, position.y, position.z], np.float64)
    with np.errstate(over="ignore"):
        qn = float(np.linalg.norm(q))
    if not (np.isfinite(qn) and np.isfinite(t).all() and qn > 1e-6):
        raise ValueError(f"non-finite {what} or a zero quaternion")
    return t, matrix_from_quaternion(q)


def _planar(t: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The planar pose (x, y, yaw) [3] of a rigid transform (yaw of R's x axis in the xy plane)."""
    return np.array([t[0], t[1], math.atan2(R[1, 0], R[0, 0])])


def _odometry_from_tf(msg, cfg: BagsConfig, where: str, pairs: set[tuple[str, str]]) -> list[tuple[int, np.ndarray]]:
    """(stamp ns, (x, y, yaw) [3]) of each ``cfg.odom_frame`` -> ``cfg.base_frame`` transform in a TFMessage; every
    (parent, child) pair seen is added to ``pairs`` (for the error when none matches).  Frame names may carry
    tf's leading slash."""
    out = []
    try:
        for tf in msg.transforms:
            parent, child = str(tf.header.frame_id).lstrip("/"), str(tf.child_frame_id).lstrip("/")
            pairs.add((parent, child))
            if parent != cfg.odom_frame.lstrip("/") or child != cfg.base_frame.lstrip("/"):
                continue
            stamp = int(tf.header.stamp.sec) * 1_000_000_000 + int(tf.header.stamp.nanosec)
            what = f"transform {parent} -> {child}: translation"
            t, R = _rigid(tf.transform.translation, tf.transform.rotation, what)
            out.append((stamp, _planar(t, R)))
    except (AttributeError, TypeError, ValueError) as err:
        raise DataError(f"{where}: {err}") from None
    return out


def read_mount(path: Path | str, cfg: BagsConfig) -> np.ndarray | None:
    """The ``base_link`` -> camera transform [4, 4] from the tf_static topic (None when absent)."""
    path = Path(path)
    reader = _open_reader(path)
    try:
        conns = [c for c in reader.connections if c.topic == cfg.tf_static_topic]
        if not conns:
            return None
        try:
            for conn, _, raw in reader.messages(connections=conns):
                for tf in reader.deserialize(raw, conn.msgtype).transforms:
                    if tf.header.frame_id == BASE_FRAME:
                        r, t = tf.transform.rotation, tf.transform.translation
                        T = np.eye(4)
                        T[:3, :3] = matrix_from_quaternion([r.x, r.y, r.z, r.w])
                        T[:3, 3] = [t.x, t.y, t.z]
                        return T
        except Exception as err:
            raise DataError(f"{path}: topic {cfg.tf_static_topic}: cannot read ({type(err).__name__}: {err})") from None
        return None
    finally:
        reader.close()
