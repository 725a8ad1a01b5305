"""ROS 2 Jackal bags: bit-exact round trip, the encodings and layouts a real driver may write,
damaged files, missing topics, bad messages, and a fuzz test that only ever raises DataError."""

from __future__ import annotations

import dataclasses
import math
import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rnr.config import BagsConfig
from rnr.errors import DataError
from rnr.io.bags import BagFrame, read_jackal_bag, read_mount, write_jackal_bag
from rnr.localization.pose import CameraTilt
from rnr.navigation.sim import camera_pose

CFG = BagsConfig()
K = np.array([[128.0, 0, 7.5], [0, 128.0, 5.5], [0, 0, 1]])


def _frames(n: int = 4, h: int = 12, w: int = 16, seed: int = 0) -> list[BagFrame]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        xya = np.array([rng.normal(), rng.normal(), rng.uniform(-math.pi, math.pi)])
        T = camera_pose(xya, CameraTilt(0.45, math.radians(rng.normal(0, 5)), math.radians(rng.normal(0, 2))))
        depth = rng.integers(0, 6000, (h, w)).astype(np.float32) / np.float32(1000)
        out.append(BagFrame(1_700_000_000_123_456_789 + i * 100_000_000 + int(rng.integers(0, 1000)),
                            rng.integers(0, 256, (h, w, 3), dtype=np.uint8), depth, K, xya, T))
    return out


def _check_same(a: list[BagFrame], b: list[BagFrame]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.stamp_ns == y.stamp_ns
        assert np.array_equal(x.rgb, y.rgb) and np.array_equal(x.depth, y.depth) and np.array_equal(x.K, y.K)
        assert np.array_equal(x.odometry[:2], y.odometry[:2]) and abs(x.odometry[2] - y.odometry[2]) < 1e-12
        assert np.array_equal(x.T_wc[:3, 3], y.T_wc[:3, 3]) and np.abs(x.T_wc - y.T_wc).max() < 1e-12


def test_round_trip_folder_and_bare_mcap(tmp_path):
    frames = _frames()
    mount = camera_pose(np.zeros(3), CameraTilt(0.45, 0.1))
    info = write_jackal_bag(tmp_path / "bag", frames, CFG, T_base_camera=mount)
    assert info["frames"] == 4 and (tmp_path / "bag" / "metadata.yaml").exists()
    _check_same(frames, read_jackal_bag(tmp_path / "bag", CFG))
    mcap = next((tmp_path / "bag").glob("*.mcap"))
    _check_same(frames, read_jackal_bag(mcap, CFG))
    assert np.abs(read_mount(tmp_path / "bag", CFG) - mount).max() < 1e-12
    write_jackal_bag(tmp_path / "bag", frames[:2], CFG)  # replaced whole
    assert len(read_jackal_bag(tmp_path / "bag", CFG)) == 2 and read_mount(tmp_path / "bag", CFG) is None


@pytest.mark.parametrize("rgb_enc,depth_enc,padding,big", [("bgr8", "16UC1", 0, False), ("rgb8", "32FC1", 0, False),
                                                           ("rgb8", "16UC1", 6, False), ("bgr8", "16UC1", 3, True),
                                                           ("rgb8", "32FC1", 4, True)])
def test_driver_variants(tmp_path, rgb_enc, depth_enc, padding, big):
    frames = _frames(2)
    write_jackal_bag(tmp_path / "bag", frames, dataclasses.replace(CFG, compress=False), rgb_encoding=rgb_enc,
                     depth_encoding=depth_enc, row_padding=padding, bigendian=big)
    _check_same(frames, read_jackal_bag(tmp_path / "bag", CFG))
    # the raw layout, independently of the reader: row padding and byte order as declared
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "bag"]) as reader:
        conn = next(c for c in reader.connections if c.topic == CFG.depth_topic)
        msg = reader.deserialize(next(reader.messages([conn]))[2], conn.msgtype)
    dtype = (">" if big else "<") + ("u2" if depth_enc == "16UC1" else "f4")
    want = frames[0].depth if depth_enc == "32FC1" else np.rint(frames[0].depth * 1000)
    rows = np.asarray(msg.data).reshape(msg.height, msg.step)[:, :msg.width * np.dtype(dtype).itemsize]
    assert msg.encoding == depth_enc and msg.step == msg.width * np.dtype(dtype).itemsize + padding
    assert np.array_equal(rows.copy().view(dtype).astype(np.float64), want.astype(np.float64))


def test_unsynchronised_messages_are_dropped(tmp_path):
    frames = _frames(3)
    frames[1] = dataclasses.replace(frames[1], odometry=None)
    write_jackal_bag(tmp_path / "bag", frames, CFG)
    assert [f.stamp_ns for f in read_jackal_bag(tmp_path / "bag", CFG)] == [frames[0].stamp_ns, frames[2].stamp_ns]
    back = read_jackal_bag(tmp_path / "bag", CFG, require_odometry=False)
    assert len(back) == 3 and back[1].odometry is None


def test_truncated_mcap(tmp_path):
    write_jackal_bag(tmp_path / "bag", _frames(), CFG)
    mcap = next((tmp_path / "bag").glob("*.mcap"))
    data = mcap.read_bytes()
    for cut in (len(data) // 2, len(data) - 30, 10):
        mcap.write_bytes(data[:cut])
        with pytest.raises(DataError, match="bag"):
            read_jackal_bag(tmp_path / "bag", CFG)
    with pytest.raises(DataError, match="no such bag"):
        read_jackal_bag(tmp_path / "nothing", CFG)


def test_missing_topic_names_it(tmp_path):
    write_jackal_bag(tmp_path / "bag", _frames(2), CFG)
    with pytest.raises(DataError, match="topic /camera/depth/points is missing"):
        read_jackal_bag(tmp_path / "bag", dataclasses.replace(CFG, depth_topic="/camera/depth/points"))


def _one_image_bag(path, encoding: str, height: int, width: int, step: int, data: np.ndarray):
    """A bag whose colour topic carries one hand-made Image (the other topics are normal)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    f = _frames(1)[0]
    header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=f.stamp_ns // 10**9,
                                                                            nanosec=f.stamp_ns % 10**9), frame_id="c")
    img = T["sensor_msgs/msg/Image"](header=header, height=height, width=width, encoding=encoding, is_bigendian=0,
                                     step=step, data=data)
    with Writer(path / "bad", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection(CFG.rgb_topic, "sensor_msgs/msg/Image", typestore=ts)
        w.write(c, f.stamp_ns, ts.serialize_cdr(img, c.msgtype))
        c2 = w.add_connection(CFG.depth_topic, "sensor_msgs/msg/Image", typestore=ts)
        d = T["sensor_msgs/msg/Image"](header=header, height=12, width=16, encoding="16UC1", is_bigendian=0,
                                       step=32, data=np.zeros(384, np.uint8))
        w.write(c2, f.stamp_ns, ts.serialize_cdr(d, c2.msgtype))
        c3 = w.add_connection(CFG.camera_info_topic, "sensor_msgs/msg/CameraInfo", typestore=ts)
        info = T["sensor_msgs/msg/CameraInfo"](
            header=header, height=12, width=16, distortion_model="", d=np.zeros(0), k=K.reshape(-1),
            r=np.eye(3).reshape(-1), p=np.zeros(12), binning_x=0, binning_y=0,
            roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))
        w.write(c3, f.stamp_ns, ts.serialize_cdr(info, c3.msgtype))
    return path / "bad"


def test_unexpected_encoding_names_topic_and_message(tmp_path):
    bag = _one_image_bag(tmp_path, "yuv422", 12, 16, 32, np.zeros(384, np.uint8))
    with pytest.raises(DataError, match=r"topic /camera/rgb/image_color message 0: encoding 'yuv422'"):
        read_jackal_bag(bag, CFG, require_odometry=False, require_pose=False)


def test_crafted_size_is_refused_before_allocating(tmp_path):
    bag = _one_image_bag(tmp_path, "rgb8", 16000, 16000, 48000, np.zeros(100, np.uint8))
    with pytest.raises(DataError, match="100 data bytes"):
        read_jackal_bag(bag, CFG, require_odometry=False, require_pose=False)


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory):
    root = tmp_path_factory.mktemp("fuzz")
    write_jackal_bag(root / "plain", _frames(2, 6, 8), dataclasses.replace(CFG, compress=False),
                     T_base_camera=np.eye(4))
    write_jackal_bag(root / "zstd", _frames(2, 6, 8), CFG)
    return {k: next((root / k).glob("*.mcap")).read_bytes() for k in ("plain", "zstd")}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from(["plain", "zstd"]), data=st.data())
def test_fuzz_mutated_bags_raise_only_data_error(small_bag, tmp_path_factory, which, data):
    raw = bytearray(small_bag[which])
    n = data.draw(st.integers(1, 8))
    for _ in range(n):
        i = data.draw(st.integers(0, len(raw) - 1))
        raw[i] = data.draw(st.integers(0, 255))
    if data.draw(st.booleans()):
        raw = raw[:data.draw(st.integers(0, len(raw)))]
    path = tmp_path_factory.mktemp("m") / "mutated.mcap"
    path.write_bytes(bytes(raw))
    try:
        frames = read_jackal_bag(path, CFG)
    except DataError:
        return
    finally:
        shutil.rmtree(path.parent, ignore_errors=True)
    for f in frames:
        assert f.rgb.dtype == np.uint8 and f.depth.dtype == np.float32


# --------------------------------------------------------------------------- compressed colour, depth of its own


def _smooth_frames(n: int = 3, h: int = 24, w: int = 32, depth_scale: float = 1.0) -> list[BagFrame]:
    """Frames with smooth colour (JPEG keeps it close) and, at ``depth_scale`` < 1, depth of a smaller camera."""
    frames = _frames(n, h, w)
    yy, xx = np.mgrid[0:h, 0:w]
    out = []
    for k, f in enumerate(frames):
        rgb = np.stack([xx * 255 // (w - 1), yy * 255 // (h - 1), np.full_like(xx, 40 * k)], -1).astype(np.uint8)
        hd, wd = round(h * depth_scale), round(w * depth_scale)
        K_depth = None if depth_scale == 1.0 else np.diag([K[0, 0] * depth_scale, K[1, 1] * depth_scale, 1.0])
        out.append(dataclasses.replace(f, rgb=rgb, depth=f.depth[:hd, :wd].copy(), K_depth=K_depth))
    return out


DEPTH_INFO = dataclasses.replace(CFG, depth_camera_info_topic="/camera/depth/camera_info")


def test_compressed_colour_round_trip(tmp_path):
    frames = _smooth_frames()
    write_jackal_bag(tmp_path / "bag", frames, CFG, rgb_encoding="jpeg", jpeg_quality=95)
    back = read_jackal_bag(tmp_path / "bag", CFG)
    assert len(back) == len(frames)
    for a, b in zip(frames, back, strict=True):
        assert b.rgb.shape == a.rgb.shape and b.rgb.dtype == np.uint8
        assert np.abs(b.rgb.astype(int) - a.rgb.astype(int)).mean() < 2.0  # JPEG: close, not exact
        assert np.array_equal(b.depth, a.depth) and np.array_equal(b.K, a.K) and b.K_depth is None
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "bag"]) as reader:
        conn = next(c for c in reader.connections if c.topic == CFG.rgb_topic)
        msg = reader.deserialize(next(reader.messages([conn]))[2], conn.msgtype)
    assert conn.msgtype == "sensor_msgs/msg/CompressedImage" and "jpeg" in msg.format
    assert bytes(msg.data[:2]) == b"\xff\xd8"


def test_depth_at_its_own_resolution_comes_with_its_camera(tmp_path):
    frames = _smooth_frames(depth_scale=0.5)
    write_jackal_bag(tmp_path / "bag", frames, DEPTH_INFO, depth_encoding="32FC1")
    back = read_jackal_bag(tmp_path / "bag", DEPTH_INFO)
    for a, b in zip(frames, back, strict=True):
        assert b.rgb.shape == (24, 32, 3) and b.depth.shape == (12, 16)
        assert np.array_equal(b.depth, a.depth) and np.array_equal(b.K, K) and np.array_equal(b.K_depth, a.K_depth)
    with pytest.raises(DataError, match=r"colour 32x24 and depth 16x12 differ: name the depth camera's CameraInfo "
                                        r"topic in depth_camera_info_topic"):
        read_jackal_bag(tmp_path / "bag", CFG)
    with pytest.raises(ValueError, match="depth_camera_info_topic is ''"):
        write_jackal_bag(tmp_path / "other", frames, CFG)
    write_jackal_bag(tmp_path / "plain", _frames(2), CFG)  # a bag without the depth CameraInfo the params name
    with pytest.raises(DataError, match="topic /camera/depth/camera_info is missing"):
        read_jackal_bag(tmp_path / "plain", DEPTH_INFO)


def _bag_with(path, topic: str, msgtype: str, make, cfg: BagsConfig = CFG):
    """A normal two-frame bag plus one hand-made message ``make(types, header)`` of ``msgtype`` on ``topic`` (the
    bag's own connection there is left out)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from rnr.io.bags import _Messages

    m = _Messages()
    f = _frames(1)[0]
    ts = get_typestore(Stores.ROS2_HUMBLE)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        def put(t, typ, msg):
            c = w.add_connection(t, typ, typestore=ts)
            w.write(c, f.stamp_ns, ts.serialize_cdr(msg, typ))
        stamp = f.stamp_ns
        for t, typ, msg in ((cfg.rgb_topic, "sensor_msgs/msg/Image", m.image(stamp, f.rgb, "rgb8", 0, False)),
                            (cfg.depth_topic, "sensor_msgs/msg/Image",
                             m.image(stamp, np.rint(f.depth * 1000).astype(np.uint16), "16UC1", 0, False)),
                            (cfg.camera_info_topic, "sensor_msgs/msg/CameraInfo", m.camera_info(stamp, K, (16, 12)))):
            if t != topic:
                put(t, typ, msg)
        put(topic, msgtype, make(ts.types, m.header(stamp, "c")))
    return path


def _jpeg(rgb: np.ndarray) -> np.ndarray:
    import cv2

    return cv2.imencode(".jpg", rgb[..., ::-1])[1].reshape(-1)


@pytest.mark.parametrize("fmt, data, message", [
    ("png", _jpeg(np.zeros((12, 16, 3), np.uint8)), r"compressed format 'png'; only jpeg colour is read"),
    ("rgb8; theora compressed", _jpeg(np.zeros((12, 16, 3), np.uint8)), "compressed format 'rgb8; theora"),
    ("jpeg", _jpeg(np.zeros((12, 16, 3), np.uint8))[:-40], r"JPEG is truncated \(no end-of-image marker\)"),
    ("jpeg", np.zeros(50, np.uint8), r"not a JPEG image \(50 bytes\)"),
    ("jpeg", _jpeg(np.zeros((10, 16, 3), np.uint8)), "JPEG is 16x10, its CameraInfo says 16x12"),
])
def test_a_bad_compressed_colour_message_names_topic_message_and_problem(tmp_path, fmt, data, message):
    bag = _bag_with(tmp_path / "bad", CFG.rgb_topic, "sensor_msgs/msg/CompressedImage",
                    lambda T, header: T["sensor_msgs/msg/CompressedImage"](header=header, format=fmt, data=data))
    with pytest.raises(DataError, match=rf"topic /camera/rgb/image_color message 0: {message}"):
        read_jackal_bag(bag, CFG, require_odometry=False, require_pose=False)


def test_a_topic_of_another_message_type_is_named(tmp_path):
    def depth_png(T, header):  # what image_transport's compressedDepth plugin publishes
        return T["sensor_msgs/msg/CompressedImage"](header=header, format="16UC1; compressedDepth",
                                                    data=np.zeros(8, np.uint8))

    bag = _bag_with(tmp_path / "bad", CFG.depth_topic, "sensor_msgs/msg/CompressedImage", depth_png)
    with pytest.raises(DataError, match=r"topic /camera/depth/image_raw carries sensor_msgs/msg/CompressedImage; "
                                        r"expected sensor_msgs/msg/Image"):
        read_jackal_bag(bag, CFG, require_odometry=False, require_pose=False)


def test_a_truncated_bag_with_compressed_colour_names_the_file(tmp_path):
    write_jackal_bag(tmp_path / "bag", _smooth_frames(), CFG, rgb_encoding="jpeg")
    mcap = next((tmp_path / "bag").glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[:-100])
    with pytest.raises(DataError, match=rf"{mcap.parent}.*(not a readable|damaged)"):
        read_jackal_bag(tmp_path / "bag", CFG)


TF_CFG = dataclasses.replace(CFG, odom_topic="/tf")


def test_odometry_published_only_as_tf_is_read_from_its_transforms(tmp_path):
    """A robot without nav_msgs/Odometry: the odom -> base_link transforms on /tf carry it (frames named in the
    config, tf's leading slash tolerated)."""
    frames = _frames()
    write_jackal_bag(tmp_path / "bag", frames, TF_CFG, odometry_as="tf")
    _check_same(frames, read_jackal_bag(tmp_path / "bag", TF_CFG))
    slashed = dataclasses.replace(TF_CFG, odom_frame="/odom", base_frame="base_link")
    _check_same(frames, read_jackal_bag(tmp_path / "bag", slashed))
    # a Jackal's frames: odom -> base_footprint
    footprint = dataclasses.replace(TF_CFG, base_frame="base_footprint")
    write_jackal_bag(tmp_path / "jackal", frames, footprint, odometry_as="tf")
    _check_same(frames, read_jackal_bag(tmp_path / "jackal", footprint))


def test_a_tf_topic_without_the_odometry_transform_names_the_frames_it_has(tmp_path):
    write_jackal_bag(tmp_path / "bag", _frames(2), TF_CFG, odometry_as="tf")
    wrong = dataclasses.replace(TF_CFG, odom_frame="world")
    with pytest.raises(DataError, match=r"topic /tf has no world -> base_link transform \(it has: odom -> base_link\)"):
        read_jackal_bag(tmp_path / "bag", wrong)
    assert len(read_jackal_bag(tmp_path / "bag", wrong, require_odometry=False)) == 2


def test_odometry_as_tf_and_as_messages_give_the_same_frames(tmp_path):
    frames = _frames(3, seed=4)
    write_jackal_bag(tmp_path / "odom", frames, CFG)
    write_jackal_bag(tmp_path / "tf", frames, TF_CFG, odometry_as="tf")
    for a, b in zip(read_jackal_bag(tmp_path / "odom", CFG), read_jackal_bag(tmp_path / "tf", TF_CFG), strict=True):
        assert np.array_equal(a.odometry, b.odometry) and a.stamp_ns == b.stamp_ns
