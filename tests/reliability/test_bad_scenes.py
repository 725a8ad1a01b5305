"""Bad scenes, round two: damage that used to pass silently or crash, each now a DataError naming the file,
frame or key, or (with ``data.skip_bad_frames``) a counted skip.

* a JPEG whose entropy-coded data is damaged (header and end marker intact), in an export and in a ``.sens``;
* frame 0 of an odd size no longer defines the scene's image sizes (the majority does);
* a NaN or zero focal length, a colour intrinsic off by 10x;
* a zero-padded file name (``005.jpg``) and a missing colour file no longer make a frame vanish;
* a pose moved 1 km is named.

Every case works on a few frames of the real fixture copied to ``tmp_path`` (the fixture itself is never
written), and good data must load exactly as before.
"""

import shutil
import struct
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from rnr.config import ResizeConfig, from_dict
from rnr.data.prepare import check_frames, scene_entry
from rnr.data.resize import resize_all, resize_scene, resized_camera
from rnr.data.scannet import ExportReader, SensReader, decode_jpeg_rgb, open_scene
from rnr.data.scannet_layout import SceneIntrinsics, format_matrix
from rnr.data.sens_writer import write_sens
from rnr.data.store import load_scene
from rnr.errors import DataError
from tests.reliability.tiny_project import TINY_PARAMS, deep_update, run_stage

FIXTURE = Path(__file__).resolve().parents[2] / ".." / "shared" / "fixtures" / "scannet_sun3d_studyroom"
HOLOLENS = Path(__file__).resolve().parents[2] / ".." / "shared" / "fixtures" / "hololens_office"
SCENE = "scene_sun3d_studyroom"
EXPORT = FIXTURE / "export" / SCENE
SENS = FIXTURE / "sens" / SCENE / f"{SCENE}.sens"


def copy_export(root: Path, frames=range(6)) -> Path:
    """A writable copy of some of the fixture's frames: ``root/<scene>`` in the export layout."""
    scene = root / SCENE
    for sub in ("color", "depth", "pose"):
        (scene / sub).mkdir(parents=True)
    shutil.copytree(EXPORT / "intrinsic", scene / "intrinsic")
    for i in frames:
        for sub, ext in (("color", "jpg"), ("depth", "png"), ("pose", "txt")):
            shutil.copy(EXPORT / sub / f"{i}.{ext}", scene / sub / f"{i}.{ext}")
    for f in scene.rglob("*"):
        f.chmod(0o755 if f.is_dir() else 0o644)
    return scene


def scan_start(jpeg: bytes) -> int:
    """Offset of the entropy-coded data: the end of the first SOS segment."""
    i = 2
    while jpeg[i + 1] != 0xDA:
        i += 2 + int.from_bytes(jpeg[i + 2:i + 4], "big")
    return i + 2 + int.from_bytes(jpeg[i + 2:i + 4], "big")


def damage_body(jpeg: bytes, fill: bytes = bytes(64)) -> bytes:
    """``jpeg`` with ``fill`` written over the middle of its entropy-coded data (header and end marker intact)."""
    start = scan_start(jpeg)
    at = (start + len(jpeg) - 2 - len(fill)) // 2
    return jpeg[:at] + fill + jpeg[at + len(fill):]


def write_intrinsic(scene: Path, which: str, **values: float) -> None:
    """Set entries (fx, fy, cx, cy) of ``intrinsic/intrinsic_<which>.txt``."""
    f = scene / "intrinsic" / f"intrinsic_{which}.txt"
    K = np.loadtxt(f)
    for key, value in values.items():
        K[{"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2)}[key]] = value
    f.write_text(format_matrix(K))


def sens_frame_offsets(data: bytes) -> list[tuple[int, int]]:
    """(offset, length) of each frame's colour payload in a .sens file."""
    (name_len,) = struct.unpack_from("<Q", data, 4)
    pos = 12 + name_len + 292
    (n,) = struct.unpack_from("<Q", data, pos - 8)
    out = []
    for _ in range(n):
        color_bytes, depth_bytes = struct.unpack_from("<QQ", data, pos + 80)
        out.append((pos + 96, color_bytes))
        pos += 96 + color_bytes + depth_bytes
    return out


# ----------------------------------------------------------------------------- 1. damaged JPEG bodies

def test_jpeg_body_damage_on_the_fixture_is_found_and_no_clean_frame_is_flagged():
    """All 50 clean frames decode; 64 damaged bytes in the middle of each frame's entropy-coded data (zeros, and
    random bytes) are found, by libjpeg's warnings or by the seam the shifted DC values leave."""
    rng = np.random.default_rng(0)
    clean_flagged, damaged, found, by_warning = [], 0, 0, 0
    for i in range(50):
        jpeg = (EXPORT / "color" / f"{i}.jpg").read_bytes()
        try:
            decode_jpeg_rgb(jpeg, (1296, 968), f"frame {i}")
        except DataError:
            clean_flagged.append(i)
        for fill in (bytes(64), rng.integers(0, 256, 64, dtype=np.uint8).tobytes()):
            damaged += 1
            try:
                decode_jpeg_rgb(damage_body(jpeg, fill), (1296, 968), f"frame {i}")
            except DataError as err:
                found += 1
                by_warning += "the decoder says: Corrupt JPEG data" in str(err)
    assert clean_flagged == []
    assert found >= 98, f"{found} of {damaged} damaged JPEGs found ({by_warning} by the decoder's warnings)"
    assert by_warning < found  # the seam check finds what the decoder does not report


def test_damaged_jpeg_body_in_an_export_is_an_error_or_a_counted_skip(tmp_path):
    clean = copy_export(tmp_path / "clean")
    scene = copy_export(tmp_path / "bad")
    for i in (2, 3):  # measured: frame 2's damage makes libjpeg warn, frame 3's decodes silently
        f = scene / "color" / f"{i}.jpg"
        f.write_bytes(damage_body(f.read_bytes()))
    reader = ExportReader(scene)
    for i, how in ((2, r"the decoder says: Corrupt JPEG data: premature end of data segment"),
                   (3, r"from the MCU at y = \d+, x = \d+ on, its Y channel is off by about [-+]\d+ levels")):
        with pytest.raises(DataError, match=rf"color/{i}\.jpg \(frame {i}\): JPEG is corrupt \({how}"):
            reader.read_color(i)
    # with skip_bad_frames: counted, and the good frames come out of resize exactly as from the clean copy
    entry = scene_entry(reader, scene.parent, 0, skip_bad=True)
    assert entry["frames"] == [0, 1, 4, 5] and entry["dropped"] == {"unreadable": [2, 3]}
    cfg = ResizeConfig(workers=1)
    resize_scene(entry, "z", cfg, tmp_path / "bad.npz")
    resize_scene({**entry, "root": str(clean.parent)}, "z", cfg, tmp_path / "clean.npz")
    bad, good = load_scene(tmp_path / "bad.npz"), load_scene(tmp_path / "clean.npz")
    np.testing.assert_array_equal(bad.rgb, good.rgb)
    np.testing.assert_array_equal(bad.depth, good.depth)
    # without: the manifest keeps the frames (colour is not decoded there) and resize stops, naming the file
    entry = scene_entry(ExportReader(scene), scene.parent, 0, skip_bad=False)
    assert entry["frames"] == list(range(6))
    for i in (2, 3):
        with pytest.raises(DataError, match=rf"color/{i}\.jpg \(frame {i}\): JPEG is corrupt"):
            resize_scene({**entry, "frames": [0, i]}, "z", cfg, tmp_path / "x.npz")


def test_damaged_jpeg_body_in_a_sens_file_is_an_error_or_a_counted_skip(tmp_path):
    data = bytearray(SENS.read_bytes())
    offsets = sens_frame_offsets(bytes(data))
    for i in (2, 3):
        at, length = offsets[i]
        data[at:at + length] = damage_body(bytes(data[at:at + length]))
    path = tmp_path / "sens" / SCENE / f"{SCENE}.sens"
    path.parent.mkdir(parents=True)
    path.write_bytes(bytes(data))
    reader = SensReader(path)
    for i in (2, 3):
        with pytest.raises(DataError, match=rf"{path} \(frame {i}\): JPEG is corrupt"):
            reader.read_color(i)
    kept, dropped = check_frames(reader, 0, skip_bad=True)
    assert dropped["unreadable"] == [2, 3] and dropped["invalid_pose"] == [17] and len(kept) == 47
    entry = scene_entry(reader, path.parent.parent, 0, skip_bad=False)
    with pytest.raises(DataError, match=rf"{path} \(frame 3\): JPEG is corrupt"):
        resize_scene({**entry, "frames": [0, 3]}, "z", ResizeConfig(workers=1), tmp_path / "x.npz")


# ----------------------------------------------------------------------------- 2. frame 0 of another size

def test_an_odd_frame_0_does_not_set_the_scene_size_and_is_the_frame_named(tmp_path):
    scene = copy_export(tmp_path / "export")
    depth = cv2.imread(str(EXPORT / "depth" / "0.png"), cv2.IMREAD_UNCHANGED)
    cv2.imwrite(str(scene / "depth" / "0.png"), cv2.resize(depth, (320, 240), interpolation=cv2.INTER_NEAREST))
    colour = cv2.imread(str(EXPORT / "color" / "1.jpg"))
    cv2.imwrite(str(scene / "color" / "1.jpg"), cv2.resize(colour, (640, 480), interpolation=cv2.INTER_AREA))
    reader = ExportReader(scene)
    assert reader.intrinsics.depth_size == (640, 480) and reader.intrinsics.color_size == (1296, 968)
    kept, dropped = check_frames(reader, 0, skip_bad=True)
    assert kept == [2, 3, 4, 5] and dropped["unreadable"] == [0, 1]
    with pytest.raises(DataError, match=r"depth/0\.png \(frame 0\): PNG is 320x240, expected 640x480"):
        check_frames(reader, 0, skip_bad=False)
    with pytest.raises(DataError, match=r"color/1\.jpg \(frame 1\): JPEG is 640x480, expected 1296x968"):
        reader.read_color(1)


# ----------------------------------------------------------------------------- 3. NaN / zero focal lengths

@pytest.mark.parametrize("which, key, value, shown", [("color", "fx", float("nan"), "nan"), ("depth", "fx", 0.0, "0"),
                                                      ("depth", "fy", -570.0, "-570"), ("color", "cy", float("inf"),
                                                                                         "inf")])
def test_a_nan_or_zero_intrinsic_is_an_error_naming_the_file_and_value(tmp_path, which, key, value, shown):
    scene = copy_export(tmp_path / "export", frames=range(3))
    write_intrinsic(scene, which, **{key: value})
    with pytest.raises(DataError, match=rf"intrinsic/intrinsic_{which}\.txt: {key} = {shown}, must be a finite"):
        open_scene(scene.parent, SCENE)


def test_a_nan_intrinsic_in_a_sens_header_or_a_tiny_focal_length_is_an_error(tmp_path):
    K = np.array([[40.0, 0, 20], [0, 40, 15], [0, 0, 1]])
    bad = K.copy()
    bad[0, 0] = np.nan
    frames = [(np.full((30, 40, 3), 100, np.uint8), np.full((24, 32), 1500, np.uint16), np.eye(4), 0)]
    write_sens(tmp_path / "a.sens", SceneIntrinsics(bad, K, (40, 30), (32, 24), np.eye(4), np.eye(4)), frames)
    with pytest.raises(DataError, match=r"a\.sens \(header: colour intrinsics\): fx = nan"):
        SensReader(tmp_path / "a.sens")
    nan_extrinsic = np.eye(4)
    nan_extrinsic[0, 3] = np.nan
    write_sens(tmp_path / "b.sens", SceneIntrinsics(K, K, (40, 30), (32, 24), np.eye(4), nan_extrinsic), frames)
    with pytest.raises(DataError, match=r"b\.sens \(header: depth extrinsic\): extrinsic holds non-finite"):
        SensReader(tmp_path / "b.sens")
    with pytest.raises(DataError, match=r"fx 0\.0001, fy 0\.0001 makes a \d+x\d+ image"):
        resized_camera(np.array([[1e-4, 0, 320], [0, 1e-4, 240], [0, 0, 1]]), (640, 480), 128.0, 2)


def test_intrinsics_damaged_after_prepare_stop_resize_workers_with_the_file_named(tmp_path):
    """The resize stage's process pool used to die with ``ValueError: cannot convert float NaN to integer``."""
    scene = copy_export(tmp_path / "export", frames=range(3))
    entry = scene_entry(ExportReader(scene), scene.parent, 0, skip_bad=False)
    write_intrinsic(scene, "depth", fx=float("nan"))
    cfg = from_dict({"resize": {"workers": 2}})
    manifest = {"splits": {"test": {"up": "z", "scenes": [entry, {**entry, "name": SCENE}]}}}
    with pytest.raises(DataError, match=r"intrinsic_depth\.txt: fx = nan, must be a finite positive focal length"):
        resize_all(cfg, manifest, tmp_path / "resized")


def test_prepare_stage_reports_a_nan_intrinsic_in_one_line_and_exits_2(tmp_path):
    scene = copy_export(tmp_path / "scans", frames=range(3))
    write_intrinsic(scene, "color", fx=float("nan"))
    project = tmp_path / "project"
    project.mkdir()
    (project / "params.yaml").write_text(yaml.safe_dump(deep_update(TINY_PARAMS, {
        "data": {"train": {"scenes": 1}, "test": {"source": "scannet", "root": str(scene.parent), "scenes": [SCENE]}},
        "synthetic": {"frames_per_scene": 3, "width": 80, "height": 60, "fx": 72.2, "fy": 72.2, "cx": 39.9,
                      "cy": 30.3, "max_rooms": 1, "workers": 1}})))
    result = run_stage(project, "prepare_data")
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert lines[-1].startswith("prepare_data: error: ") and "intrinsic_color.txt: fx = nan" in lines[-1], lines
    assert "Traceback" not in result.stderr + result.stdout


# ----------------------------------------------------------------------------- 4a. colour intrinsic off by 10x

@pytest.mark.parametrize("scale, message", [(10.0, r"the colour camera sees only 1% of the depth camera's view"),
                                            (0.1, r"the depth camera sees only 1% of the colour camera's view")])
def test_a_colour_focal_length_off_by_10x_is_an_error_naming_the_file(tmp_path, scale, message):
    scene = copy_export(tmp_path / "export", frames=range(3))
    entry = scene_entry(ExportReader(scene), scene.parent, 0, skip_bad=False)  # intact: colour overlaps depth
    write_intrinsic(scene, "color", fx=1154.943 * scale, fy=1154.943 * scale)
    for run in (lambda: scene_entry(ExportReader(scene), scene.parent, 0, skip_bad=True),
                lambda: resize_scene(entry, "z", ResizeConfig(workers=1), tmp_path / "x.npz")):
        with pytest.raises(DataError, match=rf"intrinsic/intrinsic_color\.txt: {message}"):
            run()


def test_a_principal_point_off_by_10x_is_an_error(tmp_path):
    scene = copy_export(tmp_path / "export", frames=range(3))
    write_intrinsic(scene, "color", cx=6485.1)
    with pytest.raises(DataError, match=r"intrinsic_color\.txt: the colour camera sees only 0% .*cx 6485\.1"):
        scene_entry(ExportReader(scene), scene.parent, 0, skip_bad=False)


# ----------------------------------------------------------------------------- 4b. frames that vanished

def test_a_zero_padded_name_is_read_as_its_frame_and_two_names_for_one_frame_are_an_error(tmp_path):
    scene = copy_export(tmp_path / "export")
    (scene / "color" / "5.jpg").rename(scene / "color" / "005.jpg")
    (scene / "pose" / "4.txt").rename(scene / "pose" / "04.txt")
    reader = ExportReader(scene)
    assert reader.frame_ids == list(range(6))
    kept, dropped = check_frames(reader, 0, skip_bad=True)
    assert kept == list(range(6)) and not any(dropped.values())
    np.testing.assert_array_equal(reader.read_color(5), ExportReader(EXPORT).read_color(5))
    shutil.copy(scene / "color" / "005.jpg", scene / "color" / "5.jpg")
    with pytest.raises(DataError, match=r"color/005\.jpg and \S+/color/5\.jpg: two files for frame 5"):
        ExportReader(scene)


def test_a_frame_without_its_colour_file_is_named_or_counted_not_dropped_silently(tmp_path):
    scene = copy_export(tmp_path / "export")
    (scene / "color" / "4.jpg").unlink()
    reader = ExportReader(scene)
    assert 4 in reader.frame_ids
    with pytest.raises(DataError, match=r"color/4\.jpg: missing \(frame 4 has depth/4\.png and pose/4\.txt\)"):
        check_frames(reader, 0, skip_bad=False)
    entry = scene_entry(reader, scene.parent, 0, skip_bad=True)
    assert entry["frames"] == [0, 1, 2, 3, 5] and entry["dropped"] == {"unreadable": [4]}


# ----------------------------------------------------------------------------- 4c. a pose moved 1 km

def test_a_pose_moved_1km_is_named_or_a_counted_skip(tmp_path):
    scene = copy_export(tmp_path / "export", frames=range(8))
    pose = np.loadtxt(scene / "pose" / "3.txt")
    pose[0, 3] += 1000.0
    (scene / "pose" / "3.txt").write_text(format_matrix(pose))
    with pytest.raises(DataError, match=rf"scene {SCENE}: 1 frame\(s\) with an outlier pose.*"
                                        r"pose/3\.txt \(frame 3\): 1000\.\d m"):
        scene_entry(ExportReader(scene), scene.parent, 0, skip_bad=False)
    entry = scene_entry(ExportReader(scene), scene.parent, 0, skip_bad=True)
    assert entry["dropped"] == {"outlier_pose": [3]} and 3 not in entry["frames"] and len(entry["frames"]) == 7
    info = resize_scene(entry, "auto", ResizeConfig(workers=1), tmp_path / "x.npz")  # no "0 up-facing points"
    assert info["frames"] == 7


# ----------------------------------------------------------------------------- good data: as before

@pytest.mark.parametrize("root, name, frames, dropped", [
    (FIXTURE / "export", SCENE, 49, {"invalid_pose": [17]}),
    (FIXTURE / "sens", SCENE, 49, {"invalid_pose": [17]}),
    (HOLOLENS / "export", "hololens_office", 373, {}),
])
def test_the_real_fixtures_load_as_before_with_every_check_on(root, name, frames, dropped):
    """``skip_bad`` decodes every colour image too: no clean frame of either fixture is flagged."""
    reader = open_scene(root, name)
    entries = [scene_entry(reader, root, 0, skip_bad=skip) for skip in (False, True)]
    for entry in entries:
        assert len(entry["frames"]) == frames and entry["dropped"] == dropped
    assert entries[0] == entries[1]


def test_a_thin_band_along_an_mcu_row_is_not_a_seam():
    """A dark band (a skirting board) that crosses an MCU row boundary with a one-row step, as on a rendered
    synthetic frame (synth_train_023, frame 30, 2026-12-23), steps on two boundaries like a shifted DC value
    does, but steps back after it: a clean frame, not a corrupt one."""
    rng = np.random.default_rng(0)
    img = np.full((480, 640, 3), (110, 95, 105), np.uint8)
    img = np.clip(img.astype(int) + rng.normal(0, 6, (480, 640, 1)).astype(int), 0, 255).astype(np.uint8)
    for x in range(640):
        top = 336 if x < 208 else 320
        img[top:top + 14, x] = (40, 30, 25)
    ok, buf = cv2.imencode(".jpg", img[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, 90])
    assert ok
    decoded = decode_jpeg_rgb(buf.tobytes(), (640, 480), "band")
    assert decoded.shape == (480, 640, 3)
