"""Readers for ScanNet scenes: raw SensorData ``.sens`` files and export folders.

A ScanNet root holds one folder per scene, either ``<name>/<name>.sens`` (the raw stream, layout
in :mod:`rnr.data.sens_writer`) or the export layout ``<name>/{color,depth,pose,intrinsic}``
(:mod:`rnr.data.scannet_layout`).  :func:`open_scene` reads the export folder when there is one
(any of its four sub-folders present) and the ``.sens`` file only when there is none: an export
is what a user made on purpose, and a partial export is an error rather than a silent fallback.

Readers return what the files hold and judge nothing about it: poses may be ``-inf`` (ScanNet's
"no pose"), depth 0 is "no depth", and registering colour to depth is the resize stage's job.
Corrupt, truncated or inconsistent files raise :class:`rnr.errors.DataError` naming the file
and frame.  Every size read from a ``.sens`` file is checked against the file's real size before
anything is allocated or sought, and images are checked against the header's size before they
are decoded.
"""

from __future__ import annotations

import re
import struct
import zlib
from abc import ABC, abstractmethod
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

import cv2
import numpy as np

from rnr.data.scannet_layout import SceneIntrinsics
from rnr.errors import DataError

MAX_PIXELS = 1 << 26
"""Largest image (W * H) a reader accepts, a guard against crafted sizes (8192 x 8192)."""

_EXPORT_DIRS = ("color", "depth", "pose", "intrinsic")
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"
_SOF_MARKERS = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}


def _where(path: Path, frame: int | None) -> str:
    return f"{path}" if frame is None else f"{path} (frame {frame})"


# ----------------------------------------------------------------------------- image decoding

def _check_size(kind: str, wh: tuple[int, int], size: tuple[int, int], where: str) -> None:
    if tuple(wh) != tuple(size) or not 0 < wh[0] * wh[1] <= MAX_PIXELS:
        raise DataError(f"{where}: {kind} is {wh[0]}x{wh[1]}, expected {size[0]}x{size[1]}")


def _jpeg_size(data: bytes) -> tuple[int, int] | None:
    """(W, H) from a JPEG's first SOF segment; None if the header is not well formed."""
    if data[:2] != b"\xff\xd8":
        return None
    i, n = 2, len(data)
    while i + 4 <= n:
        if data[i] != 0xFF:
            return None
        marker = data[i + 1]
        if marker == 0xFF:
            i += 1
            continue
        if marker == 0x01 or 0xD0 <= marker <= 0xD8:
            i += 2
            continue
        if marker in (0xD9, 0xDA):
            return None
        if marker in _SOF_MARKERS:
            if i + 9 > n:
                return None
            return int.from_bytes(data[i + 7:i + 9], "big"), int.from_bytes(data[i + 5:i + 7], "big")
        length = int.from_bytes(data[i + 2:i + 4], "big")
        if length < 2:
            return None
        i += 2 + length
    return None


def decode_jpeg_rgb(data: bytes, size: tuple[int, int], where: str) -> np.ndarray:
    """JPEG bytes -> uint8 [H, W, 3] RGB.  The header must say ``size`` (W, H) before anything is
    decoded, and the end-of-image marker must be there (a truncated JPEG decodes to grey rows)."""
    wh = _jpeg_size(data)
    if wh is None:
        raise DataError(f"{where}: not a JPEG image (bad header)")
    _check_size("JPEG", wh, size, where)
    if not data.rstrip(b"\x00").endswith(b"\xff\xd9"):
        raise DataError(f"{where}: JPEG is truncated (no end-of-image marker)")
    try:
        bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR | cv2.IMREAD_IGNORE_ORIENTATION)
    except cv2.error as exc:
        raise DataError(f"{where}: JPEG does not decode ({exc})") from exc
    if bgr is None or bgr.shape[:2] != (wh[1], wh[0]):
        raise DataError(f"{where}: JPEG does not decode")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _png_header(data: bytes) -> tuple[int, int, int, int] | None:
    """(W, H, bit depth, colour type) from a PNG's IHDR; None if it is not a PNG."""
    if len(data) < 26 or data[:8] != _PNG_SIGNATURE or data[12:16] != b"IHDR":
        return None
    w, h = struct.unpack(">II", data[16:24])
    return w, h, data[24], data[25]


def _png_size(data: bytes) -> tuple[int, int] | None:
    head = _png_header(data)
    return None if head is None else head[:2]


def _decode_png(data: bytes, size: tuple[int, int], where: str, depth16: bool) -> np.ndarray:
    head = _png_header(data)
    if head is None:
        raise DataError(f"{where}: not a PNG image (bad header)")
    w, h, bits, colour = head
    _check_size("PNG", (w, h), size, where)
    if depth16 and (bits, colour) != (16, 0):
        raise DataError(f"{where}: depth PNG must be 16-bit greyscale, got bit depth {bits}, colour type {colour}")
    if not data.endswith(_PNG_IEND):
        raise DataError(f"{where}: PNG is truncated (no IEND chunk)")
    flags = cv2.IMREAD_UNCHANGED if depth16 else cv2.IMREAD_COLOR
    try:
        img = cv2.imdecode(np.frombuffer(data, np.uint8), flags)
    except cv2.error as exc:
        raise DataError(f"{where}: PNG does not decode ({exc})") from exc
    if img is None or img.shape[:2] != (h, w):
        raise DataError(f"{where}: PNG does not decode")
    return img


def decode_depth_png(data: bytes, size: tuple[int, int], where: str) -> np.ndarray:
    """16-bit greyscale PNG bytes -> uint16 [H, W]; ``size`` (W, H) is checked before decoding."""
    depth = _decode_png(data, size, where, depth16=True)
    if depth.dtype != np.uint16 or depth.ndim != 2:
        raise DataError(f"{where}: depth PNG decodes to {depth.dtype} {depth.shape}, expected uint16 [H, W]")
    return depth


def _decode_png_rgb(data: bytes, size: tuple[int, int], where: str) -> np.ndarray:
    return cv2.cvtColor(_decode_png(data, size, where, depth16=False), cv2.COLOR_BGR2RGB)


# ----------------------------------------------------------------------------- readers

class SceneReader(ABC):
    """One scene's frames, read on demand.

    ``name``: scene name; ``path``: the scene folder (export) or the ``.sens`` file;
    ``intrinsics``: camera model; ``frame_ids``: frame indices in order.  Depth in metres is
    ``read_depth(i) / intrinsics.depth_shift``.  An id not in ``frame_ids`` raises KeyError.
    """

    def __init__(self, name: str, path: Path, intrinsics: SceneIntrinsics, frame_ids: list[int]):
        self.name = name
        self.path = path
        self.intrinsics = intrinsics
        self.frame_ids = frame_ids
        self._ids = frozenset(frame_ids)

    @abstractmethod
    def read_pose(self, i: int) -> np.ndarray:
        """Camera-to-world float64 [4, 4], as stored (may hold -inf/NaN)."""

    @abstractmethod
    def read_color(self, i: int) -> np.ndarray:
        """uint8 [Hc, Wc, 3] RGB."""

    @abstractmethod
    def read_depth(self, i: int) -> np.ndarray:
        """uint16 [Hd, Wd] raw depth (0 = none)."""

    def read_timestamp(self, i: int) -> int | None:
        """Colour timestamp (ScanNet: microseconds) where the format stores one, else None."""
        self._check_id(i)
        return None

    def _check_id(self, i: int) -> None:
        if i not in self._ids:
            raise KeyError(f"{self.path}: no frame {i}")


def _read_bytes(path: Path, frame: int | None = None) -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        raise DataError(f"{_where(path, frame)}: cannot read ({exc.strerror or exc})") from exc


def read_matrix_4x4(path: Path, frame: int | None = None) -> np.ndarray:
    """A text file of 4 lines of 4 numbers (``inf``/``nan`` allowed) -> float64 [4, 4]."""
    text = _read_bytes(path, frame).decode("utf-8", errors="replace")
    try:
        rows = [[float(t) for t in line.split()] for line in text.splitlines() if line.strip()]
    except ValueError as exc:
        raise DataError(f"{_where(path, frame)}: not a matrix of numbers ({exc})") from exc
    if len(rows) != 4 or any(len(r) != 4 for r in rows):
        raise DataError(f"{_where(path, frame)}: expected 4 lines of 4 numbers, "
                        f"got {len(rows)} lines of {[len(r) for r in rows]} numbers")
    return np.array(rows, dtype=np.float64)


def _numbered(folder: Path, suffix: str) -> dict[int, Path]:
    """{i: folder/<i><suffix>} for the files named by a plain decimal number."""
    if not folder.is_dir():
        return {}
    pattern = re.compile(rf"(0|[1-9][0-9]*){re.escape(suffix)}")
    return {int(p.name[:-len(suffix)]): p for p in folder.iterdir() if pattern.fullmatch(p.name)}


class ExportReader(SceneReader):
    """A scene folder in the export layout.

    Frames are the ``i`` with ``color/<i>.jpg``, sorted numerically; each needs ``depth/<i>.png``
    and ``pose/<i>.txt``.  Colour and depth sizes are those of the first frame; every frame must
    match them.  Missing ``extrinsic_*.txt`` mean identity.  The export stores no depth shift:
    ``depth_shift`` (ScanNet: 1000, millimetres) is given.
    """

    def __init__(self, path: Path | str, name: str | None = None, depth_shift: float = 1000.0):
        path = Path(path)
        colors = _numbered(path / "color", ".jpg")
        if not colors:
            raise DataError(f"{path / 'color'}: no frames color/<i>.jpg")
        frame_ids = sorted(colors)
        self._depths = _numbered(path / "depth", ".png")
        self._poses = _numbered(path / "pose", ".txt")
        for i in frame_ids:
            for table, sub, suffix in ((self._depths, "depth", ".png"), (self._poses, "pose", ".txt")):
                if i not in table:
                    raise DataError(f"{path / sub / f'{i}{suffix}'}: missing (frame {i} has color/{i}.jpg)")
        self._colors = colors
        first = frame_ids[0]
        intrinsics = SceneIntrinsics(
            K_color=self._intrinsic(path, "intrinsic_color.txt"),
            K_depth=self._intrinsic(path, "intrinsic_depth.txt"),
            color_size=self._first_size(colors[first], first, _jpeg_size),
            depth_size=self._first_size(self._depths[first], first, _png_size),
            extrinsic_color=self._extrinsic(path, "extrinsic_color.txt"),
            extrinsic_depth=self._extrinsic(path, "extrinsic_depth.txt"),
            depth_shift=float(depth_shift),
        )
        super().__init__(name or path.name, path, intrinsics, frame_ids)

    @staticmethod
    def _intrinsic(path: Path, fname: str) -> np.ndarray:
        return read_matrix_4x4(path / "intrinsic" / fname)[:3, :3].copy()

    @staticmethod
    def _extrinsic(path: Path, fname: str) -> np.ndarray:
        f = path / "intrinsic" / fname
        return read_matrix_4x4(f) if f.exists() else np.eye(4)

    @staticmethod
    def _first_size(file: Path, frame: int, peek: Callable[[bytes], tuple[int, int] | None]) -> tuple[int, int]:
        wh = peek(_read_bytes(file, frame))
        if wh is None:
            raise DataError(f"{_where(file, frame)}: not a readable image header")
        return wh

    def read_pose(self, i: int) -> np.ndarray:
        self._check_id(i)
        return read_matrix_4x4(self._poses[i], i)

    def read_color(self, i: int) -> np.ndarray:
        self._check_id(i)
        f = self._colors[i]
        return decode_jpeg_rgb(_read_bytes(f, i), self.intrinsics.color_size, _where(f, i))

    def read_depth(self, i: int) -> np.ndarray:
        self._check_id(i)
        f = self._depths[i]
        return decode_depth_png(_read_bytes(f, i), self.intrinsics.depth_size, _where(f, i))


# ----------------------------------------------------------------------------- .sens

SENS_COLOR_CODECS = {0: "raw", 1: "png", 2: "jpeg"}
SENS_DEPTH_CODECS = {0: "raw_ushort", 1: "zlib_ushort"}
_FRAME_HEADER = struct.Struct("<16f4Q")
_IMU_RECORD_BYTES = 128


class _Cursor:
    """Bounded sequential reads of a file: every read is checked against the file's size first."""

    def __init__(self, fh: BinaryIO, size: int, path: Path):
        self.fh, self.size, self.path, self.pos = fh, size, path, 0

    def remaining(self) -> int:
        return self.size - self.pos

    def need(self, n: int, what: str, frame: int | None = None) -> None:
        if n > self.remaining():
            raise DataError(f"{_where(self.path, frame)}: file truncated: {what} needs {n} bytes, "
                            f"{self.remaining()} left at offset {self.pos}")

    def read(self, n: int, what: str, frame: int | None = None) -> bytes:
        self.need(n, what, frame)
        data = self.fh.read(n)
        if len(data) != n:
            raise DataError(f"{_where(self.path, frame)}: file truncated while reading {what}")
        self.pos += n
        return data

    def unpack(self, fmt: str, what: str, frame: int | None = None) -> tuple:
        return struct.unpack(fmt, self.read(struct.calcsize(fmt), what, frame))

    def skip(self, n: int, what: str, frame: int | None = None) -> int:
        """Skip ``n`` bytes; returns the offset where they start."""
        self.need(n, what, frame)
        start = self.pos
        self.pos += n
        self.fh.seek(self.pos)
        return start


def _matrix(values: tuple) -> np.ndarray:
    return np.array(values, dtype=np.float64).reshape(4, 4)


class SensReader(SceneReader):
    """A ScanNet SensorData v4 file.

    Opening parses the header and indexes every frame once (its pose, timestamps and the offsets
    and sizes of its colour and depth payloads, which are skipped, not read); ``read_color`` and
    ``read_depth`` then read one payload each.  Colour codecs: jpeg, png, raw; depth codecs:
    zlib_ushort, raw_ushort.  The file must hold all frames and the IMU record count after them.
    """

    def __init__(self, path: Path | str, name: str | None = None):
        path = Path(path)
        try:
            size = path.stat().st_size
            with path.open("rb") as fh:
                cur = _Cursor(fh, size, path)
                intrinsics, self._color_codec, self._depth_codec, n = self._read_header(cur)
                self._index_frames(cur, intrinsics, n)
                (imu,) = cur.unpack("<Q", "the IMU record count after the last frame")
                cur.need(imu * _IMU_RECORD_BYTES, f"{imu} IMU records")
        except OSError as exc:
            raise DataError(f"{path}: cannot read ({exc.strerror or exc})") from exc
        super().__init__(name or path.stem, path, intrinsics, list(range(n)))

    @staticmethod
    def _read_header(cur: _Cursor) -> tuple[SceneIntrinsics, int, int, int]:
        (version,) = cur.unpack("<I", "the version")
        if version != 4:
            raise DataError(f"{cur.path}: SensorData version {version}, only version 4 is supported")
        (name_len,) = cur.unpack("<Q", "the sensor name length")
        cur.skip(name_len, "the sensor name")
        mats = cur.unpack("<64f", "the calibration matrices")
        color_codec, depth_codec = cur.unpack("<ii", "the compression types")
        wc, hc, wd, hd = cur.unpack("<4I", "the image sizes")
        (shift,) = cur.unpack("<f", "the depth shift")
        (n,) = cur.unpack("<Q", "the frame count")
        if color_codec not in SENS_COLOR_CODECS:
            raise DataError(f"{cur.path}: colour compression {color_codec} unsupported "
                            f"(supported: {SENS_COLOR_CODECS})")
        if depth_codec not in SENS_DEPTH_CODECS:
            raise DataError(f"{cur.path}: depth compression {depth_codec} unsupported "
                            f"(supported: {SENS_DEPTH_CODECS})")
        for what, w, h in (("colour", wc, hc), ("depth", wd, hd)):
            if not 0 < w * h <= MAX_PIXELS:
                raise DataError(f"{cur.path}: {what} size {w}x{h} out of range")
        if not (np.isfinite(shift) and shift > 0):
            raise DataError(f"{cur.path}: depth shift {shift} must be positive")
        cur.need(n * _FRAME_HEADER.size, f"the headers of {n} frames")
        intrinsics = SceneIntrinsics(
            K_color=_matrix(mats[0:16])[:3, :3].copy(), extrinsic_color=_matrix(mats[16:32]),
            K_depth=_matrix(mats[32:48])[:3, :3].copy(), extrinsic_depth=_matrix(mats[48:64]),
            color_size=(wc, hc), depth_size=(wd, hd), depth_shift=float(shift),
        )
        return intrinsics, color_codec, depth_codec, n

    def _index_frames(self, cur: _Cursor, intrinsics: SceneIntrinsics, n: int) -> None:
        wc, hc = intrinsics.color_size
        wd, hd = intrinsics.depth_size
        self._poses = np.empty((n, 4, 4))
        self._timestamps = np.empty(n, dtype=np.uint64)
        self._payloads = np.empty((n, 4), dtype=np.int64)
        for k in range(n):
            head = _FRAME_HEADER.unpack(cur.read(_FRAME_HEADER.size, "the frame header", k))
            color_bytes, depth_bytes = head[18], head[19]
            if self._color_codec == 0 and color_bytes != wc * hc * 3:
                raise DataError(f"{_where(cur.path, k)}: raw colour of {color_bytes} bytes, expected {wc * hc * 3}")
            if self._depth_codec == 0 and depth_bytes != wd * hd * 2:
                raise DataError(f"{_where(cur.path, k)}: raw depth of {depth_bytes} bytes, expected {wd * hd * 2}")
            self._poses[k] = _matrix(head[:16])
            self._timestamps[k] = head[16]
            self._payloads[k, 0:2] = cur.skip(color_bytes, "the colour image", k), color_bytes
            self._payloads[k, 2:4] = cur.skip(depth_bytes, "the depth image", k), depth_bytes

    def _payload(self, i: int, depth: bool) -> bytes:
        self._check_id(i)
        offset, length = (int(v) for v in self._payloads[i, slice(2, 4) if depth else slice(0, 2)])
        try:
            with self.path.open("rb") as fh:
                fh.seek(offset)
                data = fh.read(length)
        except OSError as exc:
            raise DataError(f"{_where(self.path, i)}: cannot read ({exc.strerror or exc})") from exc
        if len(data) != length:
            raise DataError(f"{_where(self.path, i)}: file truncated since it was opened")
        return data

    def read_pose(self, i: int) -> np.ndarray:
        self._check_id(i)
        return self._poses[i].copy()

    def read_timestamp(self, i: int) -> int:
        self._check_id(i)
        return int(self._timestamps[i])

    def read_color(self, i: int) -> np.ndarray:
        data = self._payload(i, depth=False)
        size, where = self.intrinsics.color_size, _where(self.path, i)
        if self._color_codec == 2:
            return decode_jpeg_rgb(data, size, where)
        if self._color_codec == 1:
            return _decode_png_rgb(data, size, where)
        return np.frombuffer(data, np.uint8).reshape(size[1], size[0], 3).copy()

    def read_depth(self, i: int) -> np.ndarray:
        data = self._payload(i, depth=True)
        w, h = self.intrinsics.depth_size
        if self._depth_codec == 1:
            data = _inflate(data, w * h * 2, _where(self.path, i))
        return np.frombuffer(data, "<u2").reshape(h, w).astype(np.uint16)


def _inflate(data: bytes, expected: int, where: str) -> bytes:
    """zlib stream -> exactly ``expected`` bytes (output bounded: a zlib bomb cannot allocate more)."""
    inflater = zlib.decompressobj()
    try:
        out = inflater.decompress(data, expected + 1)
    except zlib.error as exc:
        raise DataError(f"{where}: depth zlib stream does not decompress ({exc})") from exc
    if len(out) != expected or not inflater.eof:
        raise DataError(f"{where}: depth decompresses to {len(out)}{'' if inflater.eof else '+'} bytes, "
                        f"expected {expected}")
    return out


# ----------------------------------------------------------------------------- scene lookup

def _has_export(folder: Path) -> bool:
    return any((folder / sub).is_dir() for sub in _EXPORT_DIRS)


def open_scene(root: Path | str, name: str) -> SceneReader:
    """The scene ``name`` under a ScanNet ``root``: the export folder ``root/name/{color,...}`` if it
    exists, else ``root/name/name.sens``."""
    folder = Path(root) / name
    sens = folder / f"{name}.sens"
    if _has_export(folder):
        return ExportReader(folder, name)
    if sens.is_file():
        return SensReader(sens, name)
    raise DataError(f"scene {name!r}: found neither an export folder {folder}/{{{','.join(_EXPORT_DIRS)}}} "
                    f"nor {sens}")


def list_scenes(root: Path | str) -> list[str]:
    """Sorted names of the scene folders under ``root`` holding an export or a ``<name>.sens``."""
    root = Path(root)
    if not root.is_dir():
        raise DataError(f"{root}: not a folder")
    return sorted(d.name for d in root.iterdir()
                  if d.is_dir() and (_has_export(d) or (d / f"{d.name}.sens").is_file()))
