"""ScanNet readers on the real fixture (both forms), on corrupt copies of it, and under fuzzing."""

import shutil
import struct
import time
import tracemalloc
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rnr.data.scannet import ExportReader, SensReader, list_scenes, open_scene
from rnr.data.scannet_layout import SceneIntrinsics
from rnr.data.sens_writer import write_sens
from rnr.errors import DataError
from rnr.geometry import backproject, is_valid_pose, project, transform_points

FIXTURE = Path(__file__).resolve().parents[2] / ".." / "shared" / "fixtures" / "scannet_sun3d_studyroom"
SCENE = "scene_sun3d_studyroom"
EXPORT = FIXTURE / "export" / SCENE
SENS = FIXTURE / "sens" / SCENE / f"{SCENE}.sens"


@pytest.fixture(scope="module")
def sens() -> SensReader:
    reader = open_scene(FIXTURE / "sens", SCENE)
    assert isinstance(reader, SensReader)
    return reader


@pytest.fixture(scope="module")
def export() -> ExportReader:
    reader = open_scene(FIXTURE / "export", SCENE)
    assert isinstance(reader, ExportReader)
    return reader


# ----------------------------------------------------------------------------- the real fixture

def test_both_forms_agree(sens, export):
    assert sens.name == export.name == SCENE
    assert sens.frame_ids == export.frame_ids == list(range(50))
    a, b = sens.intrinsics, export.intrinsics
    np.testing.assert_allclose(a.K_color, b.K_color, atol=1e-5)
    np.testing.assert_allclose(a.K_depth, b.K_depth, atol=1e-5)
    np.testing.assert_allclose(a.extrinsic_color, b.extrinsic_color)
    np.testing.assert_allclose(a.extrinsic_depth, b.extrinsic_depth)
    assert a.color_size == b.color_size == (1296, 968)
    assert a.depth_size == b.depth_size == (640, 480)
    assert a.depth_shift == b.depth_shift == 1000.0
    for i in sens.frame_ids:
        pa, pb = sens.read_pose(i), export.read_pose(i)
        assert pa.dtype == pb.dtype == np.float64
        if i == 17:
            assert not np.isfinite(pa).any() and not np.isfinite(pb).any()
        else:
            np.testing.assert_allclose(pa, pb, atol=1e-5)
        da, db = sens.read_depth(i), export.read_depth(i)
        assert da.dtype == db.dtype == np.uint16 and da.shape == (480, 640)
        np.testing.assert_array_equal(da, db)
    for i in (0, 17, 49):
        ca, cb = sens.read_color(i), export.read_color(i)
        assert ca.dtype == cb.dtype == np.uint8 and ca.shape == cb.shape == (968, 1296, 3)
        mse = np.mean((ca.astype(np.float64) - cb) ** 2)
        assert 10 * np.log10(255 ** 2 / mse) >= 60.0


def test_colour_is_rgb(sens):
    bgr = cv2.imdecode(np.frombuffer((EXPORT / "color" / "3.jpg").read_bytes(), np.uint8), cv2.IMREAD_COLOR)
    np.testing.assert_array_equal(ExportReader(EXPORT).read_color(3), bgr[..., ::-1])


def test_timestamps(sens, export):
    assert sens.read_timestamp(0) == round(3160 * 1e6 / 30)
    assert sens.read_timestamp(49) == round(3209 * 1e6 / 30)
    assert export.read_timestamp(0) is None


def test_unknown_frame_is_key_error(sens, export):
    for reader in (sens, export):
        with pytest.raises(KeyError):
            reader.read_depth(50)


def test_depth_reprojects_onto_neighbouring_frames(sens):
    """Frame i's depth, moved to the world with T_wc(i) and into frame j, predicts frame j's depth."""
    K = sens.intrinsics.K_depth
    for i, j in [(0, 1), (16, 18), (30, 31), (0, 10)]:
        depth_i = sens.read_depth(i) / sens.intrinsics.depth_shift
        depth_j = sens.read_depth(j) / sens.intrinsics.depth_shift
        pts = backproject(depth_i, K)[depth_i > 0]
        in_j = transform_points(np.linalg.inv(sens.read_pose(j)) @ sens.read_pose(i), pts)
        uv, z = project(in_j, K)
        ok = z > 0
        u, v = np.round(uv[ok]).astype(int).T
        inside = (u >= 0) & (u < 640) & (v >= 0) & (v < 480)
        measured = depth_j[v[inside], u[inside]]
        predicted = z[ok][inside]
        has = measured > 0
        assert has.sum() > 100_000
        assert np.median(np.abs(predicted[has] - measured[has])) < 0.03, (i, j)


def test_reader_speed(sens, export):
    for reader in (sens, export):
        t = time.perf_counter()
        for i in range(5):
            reader.read_color(i), reader.read_depth(i), reader.read_pose(i)
        assert (time.perf_counter() - t) / 5 < 0.2


# ----------------------------------------------------------------------------- scene lookup

def _copy_export(dst: Path, frames=range(4)) -> Path:
    for sub in ("color", "depth", "pose"):
        (dst / sub).mkdir(parents=True)
    shutil.copytree(EXPORT / "intrinsic", dst / "intrinsic")
    for i in frames:
        for sub, ext in (("color", "jpg"), ("depth", "png"), ("pose", "txt")):
            shutil.copy(EXPORT / sub / f"{i}.{ext}", dst / sub / f"{i}.{ext}")
    for f in dst.rglob("*"):
        f.chmod(0o755 if f.is_dir() else 0o644)
    return dst


def _small_intrinsics() -> SceneIntrinsics:
    return SceneIntrinsics(K_color=np.array([[40.0, 0, 20], [0, 40, 15], [0, 0, 1]]),
                           K_depth=np.array([[32.0, 0, 16], [0, 32, 12], [0, 0, 1]]),
                           color_size=(40, 30), depth_size=(32, 24),
                           extrinsic_color=np.eye(4), extrinsic_depth=np.eye(4), depth_shift=1000.0)


def _small_frames(n: int = 3, seed: int = 0) -> list[tuple]:
    rng = np.random.default_rng(seed)
    frames = []
    for k in range(n):
        y, x = np.mgrid[0:30, 0:40]
        color = np.stack([x * 6, y * 8, np.full_like(x, 40 * k)], axis=-1).astype(np.uint8)
        depth = rng.integers(0, 5000, size=(24, 32)).astype(np.uint16)
        pose = np.eye(4)
        pose[:3, 3] = [k, 0.5 * k, -k]
        frames.append((color, depth, np.full((4, 4), -np.inf) if k == 1 else pose, 1000 * k + 7))
    return frames


@pytest.fixture(scope="module")
def small_sens(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("sens") / "small.sens"
    write_sens(path, _small_intrinsics(), _small_frames())
    return path


def test_open_scene_prefers_export_and_lists_scenes(tmp_path, small_sens):
    _copy_export(tmp_path / "a", frames=range(2))
    shutil.copy(small_sens, tmp_path / "a" / "a.sens")
    (tmp_path / "b").mkdir()
    shutil.copy(small_sens, tmp_path / "b" / "b.sens")
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "notes.txt").write_text("not a scene")
    assert list_scenes(tmp_path) == ["a", "b"]
    a, b = open_scene(tmp_path, "a"), open_scene(tmp_path, "b")
    assert isinstance(a, ExportReader) and a.frame_ids == [0, 1] and a.path == tmp_path / "a"
    assert isinstance(b, SensReader) and b.frame_ids == [0, 1, 2] and b.path == tmp_path / "b" / "b.sens"
    with pytest.raises(DataError) as err:
        open_scene(tmp_path, "c")
    assert str(tmp_path / "c" / "c.sens") in str(err.value) and str(tmp_path / "c") + "/{color" in str(err.value)


# ----------------------------------------------------------------------------- write_sens round trip

def test_write_sens_round_trip(small_sens):
    reader = SensReader(small_sens)
    frames = _small_frames()
    intr = _small_intrinsics()
    assert reader.name == "small" and reader.frame_ids == [0, 1, 2]
    np.testing.assert_allclose(reader.intrinsics.K_color, intr.K_color)
    np.testing.assert_allclose(reader.intrinsics.K_depth, intr.K_depth)
    assert reader.intrinsics.color_size == (40, 30) and reader.intrinsics.depth_size == (32, 24)
    for k, (color, depth, pose, stamp) in enumerate(frames):
        np.testing.assert_array_equal(reader.read_depth(k), depth)
        np.testing.assert_array_equal(reader.read_pose(k), pose)
        assert reader.read_timestamp(k) == stamp
        assert np.abs(reader.read_color(k).astype(int) - color).mean() < 3


def test_write_sens_checks_sizes(tmp_path):
    color, depth, pose, stamp = _small_frames(1)[0]
    with pytest.raises(ValueError, match="frame 0: depth"):
        write_sens(tmp_path / "x.sens", _small_intrinsics(), [(color, depth[:10], pose, stamp)])
    assert not (tmp_path / "x.sens").exists()


# ----------------------------------------------------------------------------- corrupt .sens

def _header_end(data: bytes) -> int:
    """Offset of the first frame (the header's fixed part is 292 bytes after the name)."""
    (name_len,) = struct.unpack_from("<Q", data, 4)
    return 12 + name_len + 292


def _frame_starts(data: bytes) -> list[int]:
    (n,) = struct.unpack_from("<Q", data, _header_end(data) - 8)
    starts, pos = [], _header_end(data)
    for _ in range(n):
        starts.append(pos)
        color_bytes, depth_bytes = struct.unpack_from("<QQ", data, pos + 80)
        pos += 96 + color_bytes + depth_bytes
    return starts


def _sens_error(path: Path) -> str:
    with pytest.raises(DataError) as err:
        SensReader(path)
    assert str(path) in str(err.value)
    return str(err.value)


def test_truncated_fixture_sens(tmp_path):
    data = SENS.read_bytes()
    starts = _frame_starts(data)
    assert len(starts) == 50
    cut = tmp_path / "cut.sens"
    cut.write_bytes(data[:starts[23] + 96 + 1000])  # inside frame 23's colour JPEG
    assert "frame 23" in _sens_error(cut)
    cut.write_bytes(data[:starts[7] + 40])  # inside frame 7's header
    assert "frame 7" in _sens_error(cut)
    cut.write_bytes(data[:len(data) - 4])  # inside the IMU count
    assert "IMU" in _sens_error(cut)
    cut.write_bytes(data[:100])  # inside the header's calibration
    assert "calibration" in _sens_error(cut)
    cut.write_bytes(b"")
    _sens_error(cut)


def _patched(src: Path, dst: Path, offset: int, fmt: str, value) -> Path:
    data = bytearray(src.read_bytes())
    struct.pack_into(fmt, data, offset, value)
    dst.write_bytes(bytes(data))
    return dst


def test_absurd_sizes_fail_fast(tmp_path, small_sens):
    data = small_sens.read_bytes()
    end, first = _header_end(data), _frame_starts(data)[0]
    cases = [
        (end - 8, "<Q", 10 ** 12, "frames"),  # frame count
        (first + 80, "<Q", 50 * 10 ** 9, "colour"),  # frame 0's colour payload
        (first + 88, "<Q", 2 ** 64 - 1, "depth"),  # frame 0's depth payload
        (4, "<Q", 10 ** 15, "sensor name"),  # sensor name length
        (end - 28, "<I", 4_000_000_000, "colour size"),  # colour width
    ]
    for offset, fmt, value, word in cases:
        bad = _patched(small_sens, tmp_path / "bad.sens", offset, fmt, value)
        tracemalloc.start()
        t = time.perf_counter()
        message = _sens_error(bad)
        elapsed = time.perf_counter() - t
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert word in message
        assert elapsed < 0.5 and peak < 5_000_000, (word, elapsed, peak)


def test_version_and_codecs_checked(tmp_path, small_sens):
    end = _header_end(small_sens.read_bytes())
    assert "version 3" in _sens_error(_patched(small_sens, tmp_path / "v.sens", 0, "<I", 3))
    assert "colour compression 7" in _sens_error(_patched(small_sens, tmp_path / "c.sens", end - 36, "<i", 7))
    assert "depth compression 2" in _sens_error(_patched(small_sens, tmp_path / "d.sens", end - 32, "<i", 2))
    assert "depth shift" in _sens_error(_patched(small_sens, tmp_path / "s.sens", end - 12, "<f", -1.0))


def test_corrupt_payloads_name_file_and_frame(tmp_path, small_sens):
    data = bytearray(small_sens.read_bytes())
    start = _frame_starts(bytes(data))[2]
    color_bytes, depth_bytes = struct.unpack_from("<QQ", data, start + 80)
    depth_at = start + 96 + color_bytes
    data[depth_at + depth_bytes // 2: depth_at + depth_bytes // 2 + 8] = b"\x13" * 8
    data[start + 96 + 2: start + 96 + 4] = b"\x00\x00"  # frame 2's JPEG header
    bad = tmp_path / "bad.sens"
    bad.write_bytes(bytes(data))
    reader = SensReader(bad)
    np.testing.assert_array_equal(reader.read_depth(0), _small_frames()[0][1])
    for read in (reader.read_depth, reader.read_color):
        with pytest.raises(DataError, match=rf"{bad}.*frame 2"):
            read(2)


def test_zlib_of_wrong_size(tmp_path):
    intr = _small_intrinsics()
    short = zlib.compress(np.zeros(100, np.uint16).tobytes())
    path = tmp_path / "short.sens"
    write_sens(path, intr, _small_frames(1))
    data = bytearray(path.read_bytes())
    start = _frame_starts(bytes(data))[0]
    color_bytes, depth_bytes = struct.unpack_from("<QQ", data, start + 80)
    struct.pack_into("<Q", data, start + 88, len(short))
    depth_at = start + 96 + color_bytes
    data[depth_at:depth_at + depth_bytes] = short
    path.write_bytes(bytes(data))
    with pytest.raises(DataError, match=r"frame 0\): depth decompresses to 200 bytes, expected 1536"):
        SensReader(path).read_depth(0)


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@settings(max_examples=100, deadline=5000, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mutations=st.lists(st.tuples(st.one_of(st.integers(0, 400), st.integers(0, 10 ** 6)), st.integers(0, 255)),
                          max_size=6),
       cut=st.one_of(st.none(), st.integers(0, 10 ** 6)))
def test_fuzz_sens_reader(small_sens, fuzz_dir, mutations, cut):
    data = bytearray(small_sens.read_bytes())
    for pos, byte in mutations:
        data[pos % len(data)] = byte
    if cut is not None:
        data = data[:cut % (len(data) + 1)]
    path = fuzz_dir / "fuzzed.sens"
    path.write_bytes(bytes(data))
    try:
        reader = SensReader(path)
    except DataError as exc:
        assert str(path) in str(exc)
        return
    for i in reader.frame_ids:
        reader.read_pose(i)
        reader.read_timestamp(i)
        for read in (reader.read_color, reader.read_depth):
            try:
                img = read(i)
            except DataError as exc:
                assert str(path) in str(exc) and f"frame {i}" in str(exc)
            else:
                assert img.dtype in (np.uint8, np.uint16)


# ----------------------------------------------------------------------------- corrupt exports

def test_export_missing_pose_depth_or_colour(tmp_path):
    """A frame with one of its three files missing stays a frame, and checking or reading it names the
    missing file (so that ``data.skip_bad_frames`` can count it); a frame without colour does not vanish."""
    scene = _copy_export(tmp_path / "s")
    (scene / "pose" / "2.txt").unlink()
    (scene / "depth" / "3.png").unlink()
    (scene / "color" / "1.jpg").unlink()
    reader = ExportReader(scene)
    assert reader.frame_ids == [0, 1, 2, 3]
    reader.check_files(0)
    cases = ((2, reader.read_pose, r"pose/2\.txt: missing \(frame 2 has color/2\.jpg and depth/2\.png\)"),
             (3, reader.read_depth, r"depth/3\.png: missing \(frame 3 has color/3\.jpg and pose/3\.txt\)"),
             (1, reader.read_color, r"color/1\.jpg: missing \(frame 1 has depth/1\.png and pose/1\.txt\)"))
    for i, read, message in cases:
        for call in (reader.check_files, read):
            with pytest.raises(DataError, match=message):
                call(i)
    assert reader.read_pose(1).shape == (4, 4) and reader.read_color(2).shape == (968, 1296, 3)


def test_export_bad_pose_files(tmp_path):
    scene = _copy_export(tmp_path / "s")
    (scene / "pose" / "1.txt").write_text("1 0 0 0\n0 1 0 0\n0 0 1 0\n")
    (scene / "pose" / "2.txt").write_text("1 0 0 0\n0 1 0 0\n0 0 1 zero\n0 0 0 1\n")
    reader = ExportReader(scene)
    with pytest.raises(DataError, match=r"pose/1\.txt \(frame 1\): expected 4 lines of 4 numbers, got 3 lines"):
        reader.read_pose(1)
    with pytest.raises(DataError, match=r"pose/2\.txt \(frame 2\): not a matrix"):
        reader.read_pose(2)
    assert is_valid_pose(reader.read_pose(0))


def test_export_corrupt_images(tmp_path):
    scene = _copy_export(tmp_path / "s")
    jpg = (scene / "color" / "1.jpg").read_bytes()
    (scene / "color" / "1.jpg").write_bytes(jpg[: len(jpg) // 2])
    (scene / "color" / "2.jpg").write_bytes(np.random.default_rng(0).bytes(5000))
    png = (scene / "depth" / "1.png").read_bytes()
    (scene / "depth" / "1.png").write_bytes(png[: len(png) // 2])
    (scene / "depth" / "2.png").write_bytes(b"\x89PNG\r\n\x1a\n" + np.random.default_rng(1).bytes(5000))
    corrupt = bytearray(png)
    corrupt[len(png) // 2: len(png) // 2 + 64] = b"\x00" * 64
    (scene / "depth" / "3.png").write_bytes(bytes(corrupt))
    reader = ExportReader(scene)
    for i in (1, 2):
        with pytest.raises(DataError, match=rf"color/{i}\.jpg \(frame {i}\)"):
            reader.read_color(i)
    for i in (1, 2, 3):
        with pytest.raises(DataError, match=rf"depth/{i}\.png \(frame {i}\)"):
            reader.read_depth(i)
    assert reader.read_color(0).shape == (968, 1296, 3)


def test_export_depth_of_wrong_size_or_type(tmp_path):
    scene = _copy_export(tmp_path / "s")
    cv2.imwrite(str(scene / "depth" / "1.png"), np.zeros((240, 320), np.uint16))
    cv2.imwrite(str(scene / "depth" / "2.png"), np.zeros((480, 640), np.uint8))
    reader = ExportReader(scene)
    with pytest.raises(DataError, match=r"depth/1\.png \(frame 1\): PNG is 320x240, expected 640x480"):
        reader.read_depth(1)
    with pytest.raises(DataError, match=r"depth/2\.png \(frame 2\): depth PNG must be 16-bit greyscale"):
        reader.read_depth(2)


def test_export_intrinsics(tmp_path):
    scene = _copy_export(tmp_path / "s")
    (scene / "intrinsic" / "extrinsic_color.txt").unlink()
    (scene / "intrinsic" / "extrinsic_depth.txt").unlink()
    reader = ExportReader(scene)
    np.testing.assert_array_equal(reader.intrinsics.extrinsic_color, np.eye(4))
    np.testing.assert_array_equal(reader.intrinsics.T_color_depth, np.eye(4))
    (scene / "intrinsic" / "intrinsic_depth.txt").unlink()
    with pytest.raises(DataError, match=r"intrinsic_depth\.txt: cannot read"):
        ExportReader(scene)
    shutil.copy(EXPORT / "intrinsic" / "intrinsic_depth.txt", scene / "intrinsic" / "intrinsic_depth.txt")
    (scene / "color" / "0.jpg").write_bytes(b"garbage")  # the other frames' headers give the size
    reader = ExportReader(scene)
    assert reader.intrinsics.color_size == (1296, 968)
    with pytest.raises(DataError, match=r"color/0\.jpg \(frame 0\): not a JPEG image"):
        reader.read_color(0)
    for i in range(1, 4):
        (scene / "color" / f"{i}.jpg").write_bytes(b"garbage")
    with pytest.raises(DataError, match=r"color: no colour image with a readable header"):
        ExportReader(scene)
