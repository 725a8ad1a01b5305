"""Readers for ScanNet scenes: raw SensorData ``.sens`` files and export folders.

A ScanNet root holds one folder per scene, either ``<name>/<name>.sens`` (the raw stream, layout
in :mod:`rnr.data.sens_writer`) or the export layout ``<name>/{color,depth,pose,intrinsic}``
(:mod:`rnr.data.scannet_layout`).  :func:`open_scene` reads the export folder when there is one
(any of its four sub-folders present) and the ``.sens`` file only when there is none: an export
is what a user made on purpose, and a partial export is an error rather than a silent fallback.

Readers return what the files hold and judge nothing about it: poses may be ``-inf`` (ScanNet's
"no pose"), depth 0 is "no depth", and registering colour to depth is the resize stage's job
(:func:`check_registration` tells whether the two cameras' views overlap enough for it).
Corrupt, truncated or inconsistent files raise :class:`rnr.errors.DataError` naming the file
and frame.  Every size read from a ``.sens`` file is checked against the file's real size before
anything is allocated or sought, and images are checked against the header's size before they
are decoded.  A JPEG must also decode cleanly: libjpeg's "Corrupt JPEG data" warnings are errors,
and so is the seam that a damaged entropy-coded segment leaves when the decoder resynchronises
silently (see :func:`decode_jpeg_rgb`).  Camera matrices must hold finite, positive focal lengths
and finite principal points, and extrinsics must be finite and invertible.
"""

from __future__ import annotations

import os
import re
import struct
import sys
import threading
import zlib
from abc import ABC, abstractmethod
from collections import Counter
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


def _jpeg_frame(data: bytes) -> tuple[int, int, int, int] | None:
    """(W, H, MCU width, MCU height) from a JPEG's first SOF segment; None if the header is not well
    formed.  The MCU (the block group coded as one unit) is 8 pixels times the largest sampling factor
    (8 x 8 for a single-component image)."""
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
            if i + 10 > n:
                return None
            w, h, components = (int.from_bytes(data[i + 7:i + 9], "big"), int.from_bytes(data[i + 5:i + 7], "big"),
                                data[i + 9])
            factors = data[i + 11:i + 10 + 3 * components:3]
            if components <= 1 or len(factors) != components:
                return w, h, 8, 8
            return w, h, 8 * max(1, max(f >> 4 for f in factors)), 8 * max(1, max(f & 15 for f in factors))
        length = int.from_bytes(data[i + 2:i + 4], "big")
        if length < 2:
            return None
        i += 2 + length
    return None


def _jpeg_size(data: bytes) -> tuple[int, int] | None:
    """(W, H) from a JPEG's first SOF segment; None if the header is not well formed."""
    frame = _jpeg_frame(data)
    return None if frame is None else frame[:2]


_STDERR_LOCK = threading.Lock()
_LIBJPEG_CORRUPT = ("Corrupt JPEG data", "Premature end of JPEG file")
"""How libjpeg's warnings about damaged data begin (it prints them to stderr and decodes on)."""


def _imdecode_with_warnings(data: bytes, flags: int) -> tuple[np.ndarray | None, str]:
    """``cv2.imdecode`` and what the decoder printed on stderr meanwhile.

    OpenCV's JPEG decoder lets libjpeg print its warnings ("Corrupt JPEG data: premature end of data
    segment", "... bad Huffman code", "... N extraneous bytes before marker") and returns the image it
    made of the damaged data.  File descriptor 2 is pointed at a pipe for the call (under a lock, so that
    decodes in two threads do not take each other's warnings; the pipe never blocks a writer: any excess
    is lost, and so is what another thread prints meanwhile).  Where stderr cannot be redirected the
    image is decoded without the warnings."""
    buf = np.frombuffer(data, np.uint8)
    with _STDERR_LOCK:
        try:
            if sys.stderr is not None:
                sys.stderr.flush()  # nothing of Python's own may land in the pipe
            read_end, write_end = os.pipe()
        except (OSError, ValueError):
            return cv2.imdecode(buf, flags), ""
        saved = -1
        try:
            os.set_blocking(write_end, False)
            saved = os.dup(2)
            os.dup2(write_end, 2)
        except OSError:
            if saved >= 0:
                os.close(saved)
            os.close(read_end)
            os.close(write_end)
            return cv2.imdecode(buf, flags), ""
        chunks: list[bytes] = []
        try:
            image = cv2.imdecode(buf, flags)
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            os.close(write_end)
            os.set_blocking(read_end, False)  # a child forked meanwhile may hold the write end: never wait
            try:
                while chunk := os.read(read_end, 65536):
                    chunks.append(chunk)
            except BlockingIOError:
                pass
            os.close(read_end)
    return image, b"".join(chunks).decode("utf-8", errors="replace")


_SEAM_LEVELS = 3.0
"""Smallest jump across an MCU row boundary (YCrCb levels, the local gradient taken off) that counts."""
_SEAM_CONTRAST = 1.5
"""... and it must be this many times the jumps measured 4 rows above and below (mid-block rows)."""
_SEAM_SHARE = 0.6
"""A seam must run along at least this share of the image width (the blocks decoded from the damaged
data, just before the seam starts, may take the rest)."""


_TO_YCRCB = np.array([[0.299, 0.587, 0.114], [0.5, -0.418688, -0.081312], [-0.168736, -0.331264, 0.5]], np.float32)
"""RGB -> (Y, Cr, Cb) differences (JPEG's colour transform; its offsets cancel in differences)."""


def _boundary_jumps(rows: np.ndarray, mw: int) -> np.ndarray:
    """``rows`` [boundaries, 4, W, 3] float32 RGB: the rows y - 2 .. y + 1 around each boundary y.  Per MCU
    column, the median over its pixels of the jump from row y - 1 to y less the mean gradient either
    side, in (Y, Cr, Cb): [boundaries, columns, 3]."""
    columns = rows.shape[2] // mw
    residual = 1.5 * (rows[:, 2] - rows[:, 1]) + 0.5 * (rows[:, 0] - rows[:, 3])  # (b - a) - ((a - a2) + (b2 - b)) / 2
    residual = residual[:, :columns * mw] @ _TO_YCRCB.T
    ordered = np.sort(residual.reshape(len(rows), columns, mw, 3).transpose(0, 1, 3, 2), axis=-1)
    return ordered[..., (mw - 1) // 2:mw // 2 + 1].mean(axis=-1)


def _best_split(hit: np.ndarray) -> tuple[int, int, int, int]:
    """``hit`` [boundaries, columns, 3] 0/1: the split (total, b, c, channel) with the most counted columns,
    those >= c on boundary b and < c on boundary b + 1, among the splits with at least 2 counted columns,
    and half of its columns, on each part (0 total if there is none)."""
    nb, columns, _ = hit.shape
    splits = np.arange(columns + 1)[None, :, None]
    right = np.concatenate([np.cumsum(hit[:-1, ::-1], axis=1)[:, ::-1], np.zeros((nb - 1, 1, 3), hit.dtype)], 1)
    left = np.concatenate([np.zeros((nb - 1, 1, 3), hit.dtype), np.cumsum(hit[1:], axis=1)], 1)
    both = (right >= np.maximum(2, 0.5 * (columns - splits))) & (left >= np.maximum(2, 0.5 * splits))
    total = np.where(both, right + left, 0)
    b, c, ch = np.unravel_index(int(np.argmax(total)), total.shape)
    return int(total[b, c, ch]), int(b), int(c), int(ch)


_UNDONE_SHARE = 0.5
"""A seam must keep at least half its level one MCU row further on (both ways) in this share of its columns;
otherwise it is a band or an object's edge, not a shift (:func:`_undone`)."""


def _undone(rgb: np.ndarray, ys: np.ndarray, mcu: tuple[int, int], b: int, c: int, ch: int,
            counted: np.ndarray, level: float) -> bool:
    """Whether the seam of :func:`_best_split` (boundary ``b``, column ``c``, channel ``ch``) is content rather
    than a DC shift.

    A shift moves every later block by the same constant, so the step persists: the MCU row after the
    next one is still off from the MCU row before the seam by about ``level``.  A thin band along the
    boundary (seen on a rendered synthetic frame whose dark skirting board crosses an MCU row at a
    slight tilt) or an object's edge steps back or fades.  With the MCU rows A, B before the seam's
    boundary y and C, D after it, a shift keeps D - B and C - A at about ``level``, while a band that
    fills B loses C - A, and one that fills C loses D - B.  Per counted column (``counted`` [columns], in
    :func:`_dc_seam`'s order: columns from ``c`` on at boundary ``b``, then those before ``c`` at ``b + 1``)
    the medians over its pixel columns of both; true when fewer than :data:`_UNDONE_SHARE` of the counted
    columns keep at least half ``level`` in both."""
    mw, mh = mcu
    h, w = rgb.shape[:2]
    columns = w // mw
    cols = np.concatenate([np.arange(c, columns), np.arange(c)])[counted]
    bounds = np.concatenate([np.full(columns - c, b), np.full(c, b + 1)])[counted]
    kept = []
    for col, bd in zip(cols, bounds, strict=True):
        y = int(ys[bd])
        if y - 2 * mh < 0 or y + 2 * mh > h:
            continue
        block = rgb[y - 2 * mh:y + 2 * mh, col * mw:(col + 1) * mw].astype(np.float32) @ _TO_YCRCB[ch]
        a, b_, c_, d = (block[k * mh:(k + 1) * mh].mean(axis=0) for k in range(4))  # MCU rows A B | C D
        steps = (np.median(d - b_), np.median(c_ - a))  # over one more row after, and one more before
        kept.append(all(np.sign(level) * st >= 0.5 * abs(level) for st in steps))
    return bool(kept) and float(np.mean(kept)) < _UNDONE_SHARE


def _dc_seam(rgb: np.ndarray, mcu: tuple[int, int]) -> str | None:
    """Describes the seam a silently resynchronised JPEG shows, or None.

    When damaged entropy-coded data happens to fall back into step, libjpeg warns of nothing, but its
    DC predictors stay off: every block after the damage is shifted by one constant per channel (Y, Cr,
    Cb), to the end of the image.  That leaves a step on the MCU row boundaries around the first shifted
    MCU (column c): on the boundary above its row from column c on, on the boundary below it left of c.
    Each MCU column of each boundary gets the median of its pixels' jump across the boundary, less the
    mean gradient either side; a column counts where the jump exceeds :data:`_SEAM_LEVELS` with the
    seam's sign and :data:`_SEAM_CONTRAST` times the same measure 4 rows above and below (texture does
    not count).  A seam is a split (:func:`_best_split`) whose counted columns make up
    :data:`_SEAM_SHARE` of the width.  A shift that starts exactly at the first MCU of a row leaves a
    single straight step, which cannot be told from an edge lying on the boundary, and is not looked
    for.  On 1145 clean frames (both real fixtures in both forms, and rendered synthetic scenes) no
    split has even 2 columns on each part."""
    mw, mh = mcu
    h, w = rgb.shape[:2]
    columns = w // mw
    ys = np.arange(mh, h - 5, mh)
    if columns < 8 or len(ys) < 2 or ys[0] < 6:
        return None
    rows = rgb[(ys[:, None] + np.arange(-6, 6)).reshape(-1)].astype(np.float32).reshape(len(ys), 12, w, 3)
    jump = _boundary_jumps(rows[:, 4:8], mw)
    texture = None
    for sign in (1.0, -1.0):
        hit = (sign * jump >= _SEAM_LEVELS).astype(np.int32)
        if _best_split(hit)[0] < _SEAM_SHARE * columns:
            continue  # (clean frames stop here: the texture measure is only needed near a threshold)
        if texture is None:
            texture = np.maximum(np.abs(_boundary_jumps(rows[:, 0:4], mw)), np.abs(_boundary_jumps(rows[:, 8:12], mw)))
        total, b, c, ch = _best_split(hit & (np.abs(jump) >= _SEAM_CONTRAST * texture))
        if total >= _SEAM_SHARE * columns:
            seam = np.concatenate([jump[b, c:, ch], jump[b + 1, :c, ch]])
            level = float(np.median(seam[sign * seam >= _SEAM_LEVELS]))
            if _undone(rgb, ys, mcu, b, c, ch, sign * seam >= _SEAM_LEVELS, level):
                continue  # a thin band (a skirting board, a shelf edge) lying along the boundary: not a shift
            return (f"from the MCU at y = {ys[b]}, x = {c * mw} on, its {('Y', 'Cr', 'Cb')[ch]} channel is off by "
                    f"about {level:+.0f} levels: the seam along {total / columns:.0%} of the width that a damaged "
                    f"entropy-coded segment leaves")
    return None


def decode_jpeg_rgb(data: bytes, size: tuple[int, int], where: str) -> np.ndarray:
    """JPEG bytes -> uint8 [H, W, 3] RGB.  The header must say ``size`` (W, H) before anything is
    decoded, and the end-of-image marker must be there (a truncated JPEG decodes to grey rows).

    Damage inside the entropy-coded data keeps header and end marker intact and decodes to coloured
    blocks; it is found two ways: libjpeg's "Corrupt JPEG data" warnings (most damage), and, where the
    decoder fell back into step without a word, the seam the shifted DC values leave (:func:`_dc_seam`).
    See ``tests/reliability/test_bad_scenes.py`` for the rates measured on the real fixture."""
    frame = _jpeg_frame(data)
    if frame is None:
        raise DataError(f"{where}: not a JPEG image (bad header)")
    wh, mcu = frame[:2], frame[2:]
    _check_size("JPEG", wh, size, where)
    if not data.rstrip(b"\x00").endswith(b"\xff\xd9"):
        raise DataError(f"{where}: JPEG is truncated (no end-of-image marker)")
    try:
        bgr, printed = _imdecode_with_warnings(data, cv2.IMREAD_COLOR | cv2.IMREAD_IGNORE_ORIENTATION)
    except cv2.error as exc:
        raise DataError(f"{where}: JPEG does not decode ({exc})") from exc
    if bgr is None or bgr.shape[:2] != (wh[1], wh[0]):
        raise DataError(f"{where}: JPEG does not decode")
    complaints = [line.strip() for line in printed.splitlines() if line.strip().startswith(_LIBJPEG_CORRUPT)]
    if complaints:
        raise DataError(f"{where}: JPEG is corrupt (the decoder says: {complaints[0]})")
    rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    seam = _dc_seam(rgb, mcu)
    if seam is not None:
        raise DataError(f"{where}: JPEG is corrupt ({seam})")
    return rgb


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
    ``intrinsics_files``: where the colour and the depth camera matrices were read (for messages).
    """

    def __init__(self, name: str, path: Path, intrinsics: SceneIntrinsics, frame_ids: list[int],
                 intrinsics_files: tuple[str, str] | None = None):
        self.name = name
        self.path = path
        self.intrinsics = intrinsics
        self.frame_ids = frame_ids
        self.intrinsics_files = intrinsics_files or (str(path), str(path))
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

    def check_files(self, i: int) -> None:
        """Raises DataError naming the file if one of frame ``i``'s files is missing (cheap: no reading)."""
        self._check_id(i)

    def frame_file(self, i: int, kind: str) -> str:
        """The file holding frame ``i``'s ``kind`` ("color", "depth", "pose"), for messages."""
        self._check_id(i)
        return str(self.path)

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


def check_camera_matrix(K: np.ndarray, where: str) -> np.ndarray:
    """``K`` [3, 3] if its focal lengths are finite and positive and its principal point is finite,
    else DataError naming ``where`` and the value (a NaN or zero focal length has no image size)."""
    K = np.asarray(K, dtype=np.float64)
    for name, value in (("fx", K[0, 0]), ("fy", K[1, 1])):
        if not (np.isfinite(value) and value > 0):
            raise DataError(f"{where}: {name} = {value:g}, must be a finite positive focal length in pixels")
    for name, value in (("cx", K[0, 2]), ("cy", K[1, 2])):
        if not np.isfinite(value):
            raise DataError(f"{where}: {name} = {value:g}, must be a finite principal point in pixels")
    return K


def check_extrinsic(T: np.ndarray, where: str) -> np.ndarray:
    """``T`` [4, 4] if it is finite and invertible, else DataError naming ``where``."""
    T = np.asarray(T, dtype=np.float64)
    if not np.all(np.isfinite(T)):
        raise DataError(f"{where}: extrinsic holds non-finite values {T[~np.isfinite(T)][:4].tolist()}")
    if not np.linalg.cond(T) < 1e12:
        raise DataError(f"{where}: extrinsic is singular (not a camera-to-device transform)")
    return T


_FRAME_NAME = re.compile(r"[0-9]+")
_MAX_FRAME_DIGITS = 18


def _numbered(folder: Path, suffix: str) -> dict[int, Path]:
    """{i: folder/<i><suffix>} for the files named by a decimal number.  ScanNet writes no zero
    padding, but ``005.jpg`` is read as frame 5 rather than ignored (a frame must never vanish
    unnoticed); two names for one frame (``5.jpg`` and ``005.jpg``) are an error naming both."""
    if not folder.is_dir():
        return {}
    out: dict[int, Path] = {}
    for p in sorted(folder.iterdir()):
        stem = p.name[:-len(suffix)] if p.name.endswith(suffix) else ""
        if not _FRAME_NAME.fullmatch(stem):
            continue
        if len(stem) > _MAX_FRAME_DIGITS:
            raise DataError(f"{p}: frame number of {len(stem)} digits")
        i = int(stem)
        if i in out:
            raise DataError(f"{out[i]} and {p}: two files for frame {i}")
        out[i] = p
    return out


_HEADER_PREFIX = 4096
"""Bytes read from each image file to find its size (ScanNet's headers are well under 1 KiB); a header
not found there is searched in the whole file."""


def _header_size(file: Path, peek: Callable[[bytes], tuple[int, int] | None]) -> tuple[int, int] | None:
    try:
        with file.open("rb") as fh:
            head = fh.read(_HEADER_PREFIX)
            wh = peek(head)
            if wh is None and len(head) == _HEADER_PREFIX:
                wh = peek(head + fh.read())
    except OSError:
        return None
    return wh


def _scene_size(files: dict[int, Path], peek: Callable[[bytes], tuple[int, int] | None], kind: str,
                folder: Path) -> tuple[int, int]:
    """The image size (W, H) most of the frames' headers say (ties: the earliest frame's); frames of
    another size or with an unreadable header are then errors naming them when read."""
    counts: Counter[tuple[int, int]] = Counter()
    first: dict[tuple[int, int], int] = {}
    for i in sorted(files):
        wh = _header_size(files[i], peek)
        if wh is not None and 0 < wh[0] * wh[1] <= MAX_PIXELS:
            counts[wh] += 1
            first.setdefault(wh, i)
    if not counts:
        raise DataError(f"{folder}: no {kind} image with a readable header (first: {files[min(files)]})")
    return max(counts, key=lambda wh: (counts[wh], -first[wh]))


class ExportReader(SceneReader):
    """A scene folder in the export layout.

    Frames are the ``i`` with any of ``color/<i>.jpg``, ``depth/<i>.png``, ``pose/<i>.txt``, sorted
    numerically (zero-padded names count as their number); a frame missing one of the three is an
    error naming the missing file when it is checked or read.  Colour and depth sizes are those most
    frames' headers say (one odd frame, even frame 0, does not define them); a frame of another size
    is an error naming it.  Missing ``extrinsic_*.txt`` mean identity.  The export stores no depth
    shift: ``depth_shift`` (ScanNet: 1000, millimetres) is given.
    """

    _FILES = (("color", ".jpg"), ("depth", ".png"), ("pose", ".txt"))

    def __init__(self, path: Path | str, name: str | None = None, depth_shift: float = 1000.0):
        path = Path(path)
        self._files = {sub: _numbered(path / sub, suffix) for sub, suffix in self._FILES}
        colors, depths = self._files["color"], self._files["depth"]
        if not colors:
            raise DataError(f"{path / 'color'}: no frames color/<i>.jpg")
        frame_ids = sorted(set().union(*self._files.values()))
        if not depths:
            raise DataError(f"{path / 'depth'}: no frames depth/<i>.png")
        color_file, depth_file = path / "intrinsic" / "intrinsic_color.txt", path / "intrinsic" / "intrinsic_depth.txt"
        intrinsics = SceneIntrinsics(
            K_color=check_camera_matrix(read_matrix_4x4(color_file)[:3, :3].copy(), str(color_file)),
            K_depth=check_camera_matrix(read_matrix_4x4(depth_file)[:3, :3].copy(), str(depth_file)),
            color_size=_scene_size(colors, _jpeg_size, "colour", path / "color"),
            depth_size=_scene_size(depths, _png_size, "depth", path / "depth"),
            extrinsic_color=self._extrinsic(path, "extrinsic_color.txt"),
            extrinsic_depth=self._extrinsic(path, "extrinsic_depth.txt"),
            depth_shift=float(depth_shift),
        )
        super().__init__(name or path.name, path, intrinsics, frame_ids, (str(color_file), str(depth_file)))

    @staticmethod
    def _extrinsic(path: Path, fname: str) -> np.ndarray:
        f = path / "intrinsic" / fname
        return check_extrinsic(read_matrix_4x4(f), str(f)) if f.exists() else np.eye(4)

    def _file(self, i: int, sub: str) -> Path:
        self._check_id(i)
        f = self._files[sub].get(i)
        if f is None:
            suffix = dict(self._FILES)[sub]
            present = [f"{s}/{self._files[s][i].name}" for s, _ in self._FILES if i in self._files[s]]
            raise DataError(f"{self.path / sub / f'{i}{suffix}'}: missing (frame {i} has {' and '.join(present)})")
        return f

    def check_files(self, i: int) -> None:
        for sub, _ in self._FILES:
            self._file(i, sub)

    def frame_file(self, i: int, kind: str) -> str:
        self._check_id(i)
        f = self._files[kind].get(i)
        return str(f if f is not None else self.path / kind / f"{i}{dict(self._FILES)[kind]}")

    def read_pose(self, i: int) -> np.ndarray:
        return read_matrix_4x4(self._file(i, "pose"), i)

    def read_color(self, i: int) -> np.ndarray:
        f = self._file(i, "color")
        return decode_jpeg_rgb(_read_bytes(f, i), self.intrinsics.color_size, _where(f, i))

    def read_depth(self, i: int) -> np.ndarray:
        f = self._file(i, "depth")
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
        super().__init__(name or path.stem, path, intrinsics, list(range(n)),
                         (f"{path} (header: colour intrinsics)", f"{path} (header: depth intrinsics)"))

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
        where = {k: f"{cur.path} (header: {k})" for k in ("colour intrinsics", "depth intrinsics",
                                                             "colour extrinsic", "depth extrinsic")}
        intrinsics = SceneIntrinsics(
            K_color=check_camera_matrix(_matrix(mats[0:16])[:3, :3].copy(), where["colour intrinsics"]),
            extrinsic_color=check_extrinsic(_matrix(mats[16:32]), where["colour extrinsic"]),
            K_depth=check_camera_matrix(_matrix(mats[32:48])[:3, :3].copy(), where["depth intrinsics"]),
            extrinsic_depth=check_extrinsic(_matrix(mats[48:64]), where["depth extrinsic"]),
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


# ----------------------------------------------------------------------------- registration

MIN_SHARE_SEEN = (0.5, 0.2)
"""The colour camera must see this share of the depth image, and the depth camera this share of the
colour image (ScanNet's and the fixtures' cameras: about 1.0 and 1.0), else the intrinsics are wrong."""


def check_registration(reader: SceneReader) -> None:
    """DataError naming the intrinsics files if colour cannot be registered to depth: the cameras'
    views (on a wall 2 m away, through ``intrinsics.view_overlap``) barely overlap, as when a colour
    focal length or principal point is off by 10x.  Every frame would get the wrong colour."""
    intr = reader.intrinsics
    by_colour, by_depth = intr.view_overlap()
    colour_file, depth_file = reader.intrinsics_files

    def camera(K: np.ndarray, size: tuple[int, int]) -> str:
        K = np.asarray(K)
        return f"fx {K[0, 0]:g}, fy {K[1, 1]:g}, cx {K[0, 2]:g}, cy {K[1, 2]:g} for {size[0]}x{size[1]}"

    cameras = (f"colour: {camera(intr.K_color, intr.color_size)}; "
               f"depth ({depth_file}): {camera(intr.K_depth, intr.depth_size)}")
    if by_colour < MIN_SHARE_SEEN[0]:
        raise DataError(f"{colour_file}: the colour camera sees only {by_colour:.0%} of the depth camera's view "
                        f"(at least {MIN_SHARE_SEEN[0]:.0%} expected), so colour cannot be registered to depth; "
                        f"a wrong focal length or principal point? ({cameras})")
    if by_depth < MIN_SHARE_SEEN[1]:
        raise DataError(f"{colour_file}: the depth camera sees only {by_depth:.0%} of the colour camera's view "
                        f"(at least {MIN_SHARE_SEEN[1]:.0%} expected), so colour cannot be registered to depth; "
                        f"a wrong focal length or principal point? ({cameras})")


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
