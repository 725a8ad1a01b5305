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
