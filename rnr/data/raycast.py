"""Vectorised ray casting and shading of scenes made of portal-connected cells, boxes and vertical cylinders.

The free space is a set of convex cells (a room's inside, a door's opening through the wall); a ray
starts in the camera's cell, leaves it through the face that it reaches first, and goes on into
the next cell when it leaves through a portal (a door) or stops on that face otherwise: floors,
ceilings and walls cost one analytic slab exit per cell crossed.  Every other primitive is tested
only on the rays inside its projected screen rectangle, and only when a ray reached its room.

Rays are parameterised by z-depth: a pixel's direction is ``R @ [(u - cx) / fx, (v - cy) / fy, 1]``,
so the ray parameter at a hit is the depth map.  Surface normal codes: 0..5 = +x, -x, +y, -y, +z, -z,
6 = the side of a vertical cylinder.  Everything per pixel is float32.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from rnr.data.textures import TEX_LEVELS, TILE, TILE_BITS, Materials

NEAR = 0.01  # primitives are clipped at this camera-frame z to find their screen rectangles
_PORTAL_NEAR = 0.05  # a camera nearer than this to a portal's plane tests it on every pixel
_MIN_COS = 0.3  # least cosine of incidence used to pick a mip level (caps the blur of grazing surfaces)
_OTHER = ((1, 2), (0, 2), (0, 1))  # the in-face axes of a face whose normal is along x, y, z
_EDGES = np.array([(i, i | 1 << k) for i in range(8) for k in range(3) if not i >> k & 1])  # a box's 12 edges
_QUAD = np.array([(0, 1), (1, 2), (2, 3), (3, 0)])  # a rectangle's 4 edges


@dataclass(frozen=True)
class Cell:
    """A free box ``lo``..``hi`` [3]; ``mats`` per normal code; ``room`` (-1: not a room).

    ``portals``: ``(exit code, a0, a1, b0, b1, next cell)``: a ray leaving through the face whose
    surface normal code is ``exit code`` at in-face coordinates within ``[a0, a1] x [b0, b1]`` (the two
    other axes in x, y, z order) goes on in ``next cell``.
    """

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    mats: tuple[int, ...]
    room: int
    portals: tuple[tuple[int, float, float, float, float, int], ...]


@dataclass(frozen=True)
class Primitive:
    """A box, or a vertical cylinder inscribed in the box ``lo``..``hi`` [3]; it stands in ``room``."""

    kind: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    mats: tuple[int, ...]
    room: int


@dataclass(frozen=True)
class Shading:
    """Lambertian shading (``light`` [3] unit vector towards the light, ``ambient`` level) and the
    wall bands: a banded material reads ``skirt_mat`` below ``skirt_h`` and ``rail_mat`` on ``rail``."""

    light: tuple[float, float, float]
    ambient: float
    skirt_h: float
    skirt_mat: int
    rail: tuple[float, float]
    rail_mat: int


@functools.lru_cache(maxsize=16)
def camera_rays(fx: float, fy: float, cx: float, cy: float, width: int, height: int):
    """Camera-frame ray directions with z = 1: ``x`` [W], ``y`` [H] and their norms ``[H, W]`` (float32)."""
    x = ((np.arange(width) - cx) / fx).astype(np.float32)
    y = ((np.arange(height) - cy) / fy).astype(np.float32)
    norm = np.sqrt(x[None, :] ** 2 + y[:, None] ** 2 + 1).astype(np.float32)
    for a in (x, y, norm):
        a.setflags(write=False)
    return x, y, norm


def _exit(o, lo, hi, d, inv):
    """Where rays inside a box leave it: ray parameter [n] and exit normal code [n] uint8.

    ``lo``, ``hi``: 3 scalars or 3 arrays [n]; ``d``, ``inv``: 3 arrays [n] (directions, reciprocals).
    """
    t = [np.fmax((lo[k] - o[k]) * inv[k], (hi[k] - o[k]) * inv[k]) for k in range(3)]
    k0, k1, k2 = ((d[k] > 0).view(np.uint8) + np.uint8(2 * k) for k in range(3))
    t01 = np.fmin(t[0], t[1])
    c01 = np.where(t[0] <= t[1], k0, k1)
    return np.fmin(t01, t[2]), np.where(t01 <= t[2], c01, k2)


def _portal_quad(cell: Cell, portal: tuple) -> np.ndarray:
    """The 4 corners [4, 3] (in order around it) of a cell's portal."""
    pcode, a0, a1, b0, b1, _ = portal
    k = pcode >> 1
    ka, kb = _OTHER[k]
    quad = np.zeros((4, 3))
    quad[:, k] = cell.hi[k] if pcode & 1 else cell.lo[k]
    quad[:, ka] = (a0, a1, a1, a0)
    quad[:, kb] = (b0, b0, b1, b1)
    return quad


def screen_rects(pts: np.ndarray, edges: np.ndarray, intr, width: int, height: int):
    """Pixel rectangles ``u0, u1, v0, v1`` [P] int (half-open, clipped to the image) covering convex
    primitives given by camera-frame corners ``pts`` [P, n, 3] and their ``edges`` [E, 2], clipped at
    z = NEAR; an empty rectangle (u0 >= u1 or v0 >= v1) when a primitive is behind the camera or off-screen."""
    fx, fy, cx, cy = intr
    a, b = pts[:, edges[:, 0]], pts[:, edges[:, 1]]  # [P, E, 3]
    za, zb = a[..., 2:], b[..., 2:]
    with np.errstate(divide="ignore", invalid="ignore"):
        cut = a + (NEAR - za) / (zb - za) * (b - a)  # where the edges cross the near plane
    ok = np.concatenate([pts[..., 2] > NEAR, (za[..., 0] > NEAR) != (zb[..., 0] > NEAR)], axis=1)
    pts = np.concatenate([pts, cut], axis=1)
    z = np.where(ok, pts[..., 2], 1)
    u, v = fx * pts[..., 0] / z + cx, fy * pts[..., 1] / z + cy
    big = np.float32(1e6)
    u0 = np.floor(np.where(ok, u, big).min(1)).clip(0, width).astype(np.int64)
    u1 = (np.ceil(np.where(ok, u, -big).max(1)) + 1).clip(0, width).astype(np.int64)
    v0 = np.floor(np.where(ok, v, big).min(1)).clip(0, height).astype(np.int64)
    v1 = (np.ceil(np.where(ok, v, -big).max(1)) + 1).clip(0, height).astype(np.int64)
    return u0, u1, v0, v1


class Renderer:
    """Renders colour and z-depth of ``cells`` + ``prims`` (ids: cells first) textured by ``materials``."""

    def __init__(self, cells: list[Cell], prims: list[Primitive], materials: Materials, shading: Shading):
        self.cells, self.prims, self.shading = cells, prims, shading
        self.cell_lo = np.array([c.lo for c in cells], np.float32)
        self.cell_hi = np.array([c.hi for c in cells], np.float32)
        self.cell_room = np.array([c.room for c in cells])
        self.portal_quads = [np.array([_portal_quad(c, p) for p in c.portals], np.float32).reshape(-1, 4, 3)
                             for c in cells]
        self.prim_lo = np.array([p.lo for p in prims], np.float32).reshape(-1, 3)
        self.prim_hi = np.array([p.hi for p in prims], np.float32).reshape(-1, 3)
        self.prim_room = np.array([p.room for p in prims], np.int64)
        sel = np.array([[(i >> k) & 1 for k in range(3)] for i in range(8)], bool)
        self.corners = np.where(sel[None], self.prim_hi[:, None], self.prim_lo[:, None])  # [P, 8, 3]
        mats = np.array([c.mats for c in cells] + [p.mats for p in prims], np.int64)  # [C + P, 7]
        banded = materials.arrays()["banded"][mats]
        # material per (primitive, normal code, band: 0 plain, 1 skirting, 2 rail) [(C + P) * 7 * 3]
        self.mat_table = np.stack([mats, np.where(banded, shading.skirt_mat, mats),
                                   np.where(banded, shading.rail_mat, mats)], axis=-1).reshape(-1)
        centre = np.concatenate([np.zeros((len(cells), 2)), (self.prim_lo[:, :2] + self.prim_hi[:, :2]) / 2])
        self.cyl_c = centre.astype(np.float32)
        self.cyl_r = np.concatenate([np.zeros(len(cells)), (self.prim_hi[:, 0] - self.prim_lo[:, 0]) / 2]
                                    ).astype(np.float32)
        m = materials.arrays()
        self.tex_base = materials.bank.base.reshape(-1).astype(np.int64)
        self.texels = materials.bank.texels
        self.m_tex = (m["tex"] * TEX_LEVELS).astype(np.int64)
        self.m_su, self.m_sv, self.m_ou, self.m_ov = m["su"], m["sv"], m["ou"], m["ov"]
        self.m_log_tpm = np.log2(np.maximum(np.abs(m["su"]), np.abs(m["sv"])))
        # colour look-ups, per channel [M * 7 * 256] uint8: texel value -> tinted, shaded value per (material, code)
        light = np.asarray(shading.light, np.float32)
        normals = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float32)
        shade = np.append(shading.ambient + (1 - shading.ambient) * np.maximum(normals @ light, 0), 1.0)
        x = np.arange(256, dtype=np.float32)
        lut = (x * m["gain"][:, None, :, None] + m["bias"][:, None, :, None]) * shade[None, :, None, None]
        lut = np.clip(np.rint(lut), 0, 255).astype(np.uint8)  # [M, 7, 3, 256]
        self.lut = [np.ascontiguousarray(lut[:, :, c]).reshape(-1) for c in range(3)]

    def cell_at(self, p: np.ndarray) -> int:
        """Index of the first cell holding point ``p`` [3] (1e-4 m tolerance); ValueError if none."""
        inside = np.all((self.cell_lo - 1e-4 <= p) & (p <= self.cell_hi + 1e-4), axis=1)
        if not inside.any():
            raise ValueError(f"camera position {np.round(p, 3).tolist()} is not inside any room or door opening")
        return int(np.argmax(inside))

    def render(self, T_wc: np.ndarray, K: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        """RGB uint8 ``[H, W, 3]`` and z-depth float32 ``[H, W]`` (metres) from camera-to-world ``T_wc`` [4, 4]."""
        T = np.asarray(T_wc, np.float64)
        R, o = T[:3, :3].astype(np.float32), T[:3, 3].astype(np.float32)
        fx, fy, cx, cy = float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])
        xs, ys, norm = camera_rays(fx, fy, cx, cy, int(width), int(height))
        d = [R[k, 0] * xs[None, :] + (R[k, 1] * ys + R[k, 2])[:, None] for k in range(3)]  # [H, W] each
        with np.errstate(divide="ignore"):
            inv = [np.float32(1) / dk for dk in d]
        depth, prim, code, reached = self._trace_cells(o, R, (fx, fy, cx, cy), d, inv)
        self._trace_prims(o, R, (fx, fy, cx, cy), d, inv, depth, prim, code, reached)
        rgb = self._shade(o, d, depth, prim, code, fx, norm)
        return rgb, depth

    # ------------------------------------------------------------------ the cell shell
    def _trace_cells(self, o, R, intr, d, inv):
        """Depth, primitive (cell) and normal code [H, W] of the shell, and the rooms rays reached.

        Rays go through portals as groups ``(window, mask, cell, t_in)``: the pixels ``mask`` of an image
        window (inside the portal's screen rectangle) that entered ``cell`` at ray parameters ``t_in``."""
        h, w = d[0].shape
        c0 = self.cell_at(o)
        t, code = _exit(o, self.cell_lo[c0], self.cell_hi[c0], d, inv)
        prim = np.full(t.shape, c0, np.int64)
        reached = {int(self.cell_room[c0])}
        groups = self._through_portals(o, R, intr, d, t, code, c0, (0, h, 0, w), None)
        while groups:
            later = []
            for win, mask, cell, t_in in groups:
                sl = np.s_[win[0]:win[1], win[2]:win[3]]
                ts, cs = _exit(o, self.cell_lo[cell], self.cell_hi[cell], [x[sl] for x in d], [x[sl] for x in inv])
                ts = np.maximum(ts, t_in)
                np.copyto(t[sl], ts, where=mask)
                np.copyto(code[sl], cs, where=mask)
                np.copyto(prim[sl], cell, where=mask)
                reached.add(int(self.cell_room[cell]))
                later += self._through_portals(o, R, intr, d, ts, cs, cell, win, mask)
            groups = later
        return t, prim, code, reached

    def _through_portals(self, o, R, intr, d, t, code, cell, win, mask):
        """Groups of the rays in window ``win`` = (v0, v1, u0, u1) (``mask`` of it, or all) that leave
        ``cell`` at ``t`` through ``code`` [window] into a portal, tested inside each portal's screen rectangle."""
        portals = self.cells[cell].portals
        if not portals:
            return []
        quads = self.portal_quads[cell]
        h, w = d[0].shape
        u0, u1, v0, v1 = screen_rects((quads - o) @ R, _QUAD, intr, w, h)
        out = []
        for j, (pcode, a0, a1, b0, b1, nxt) in enumerate(portals):
            k = pcode >> 1
            if abs(quads[j, 0, k] - o[k]) < _PORTAL_NEAR:  # a camera (nearly) in a portal's plane sees it anywhere
                u0[j], u1[j], v0[j], v1[j] = 0, w, 0, h
            sub = (max(v0[j], win[0]), min(v1[j], win[1]), max(u0[j], win[2]), min(u1[j], win[3]))
            if sub[0] >= sub[1] or sub[2] >= sub[3]:
                continue
            local = np.s_[sub[0] - win[0]:sub[1] - win[0], sub[2] - win[2]:sub[3] - win[2]]
            glob = np.s_[sub[0]:sub[1], sub[2]:sub[3]]
            ts = t[local]
            ka, kb = _OTHER[k]
            pa, pb = o[ka] + ts * d[ka][glob], o[kb] + ts * d[kb][glob]
            ok = (code[local] == pcode) & (pa >= a0) & (pa <= a1) & (pb >= b0) & (pb <= b1)
            if mask is not None:
                ok &= mask[local]
            if ok.any():
                out.append((sub, ok, nxt, ts))
        return out

    # ------------------------------------------------------------------ boxes and cylinders
    def _trace_prims(self, o, R, intr, d, inv, depth, prim, code, reached):
        if not self.prims:
            return
        h, w = depth.shape
        u0, u1, v0, v1 = screen_rects((self.corners - o) @ R, _EDGES, intr, w, h)
        todo = (u1 > u0) & (v1 > v0) & np.isin(self.prim_room, list(reached))
        n_cells = len(self.cells)
        for j in np.flatnonzero(todo):
            sl = (slice(v0[j], v1[j]), slice(u0[j], u1[j]))
            hit = (self._box if self.prims[j].kind == "box" else self._cylinder)(j, o, sl, d, inv, depth)
            if hit is not None:
                t, c, m = hit
                np.copyto(depth[sl], t, where=m)
                np.copyto(prim[sl], n_cells + j, where=m)
                np.copyto(code[sl], c, where=m)

    def _box(self, j, o, sl, d, inv, depth):
        """Entry parameter, normal code and hit mask of box ``j`` on the rays ``sl`` (camera outside it)."""
        lo, hi = self.prim_lo[j], self.prim_hi[j]
        near = code = far = None
        for k in range(3):
            ik = inv[k][sl]
            if o[k] < lo[k] or o[k] > hi[k]:
                below = o[k] < lo[k]
                e = ((lo[k] if below else hi[k]) - o[k]) * ik
                x = ((hi[k] if below else lo[k]) - o[k]) * ik
                ck = np.uint8(2 * k + below)
                if near is None:
                    near, code = e, ck
                else:
                    code = np.where(e > near, ck, code)
                    near = np.fmax(near, e)
            else:
                x = np.fmax((lo[k] - o[k]) * ik, (hi[k] - o[k]) * ik)
            far = x if far is None else np.fmin(far, x)
        if near is None:
            return None
        m = (near <= far) & (near > 0) & (near < depth[sl])
        return near, code, m

    def _cylinder(self, j, o, sl, d, inv, depth):
        """Hit parameter, normal code and hit mask of vertical cylinder ``j`` on the rays ``sl``."""
        lo, hi = self.prim_lo[j], self.prim_hi[j]
        r = (hi[0] - lo[0]) / 2
        ox, oy = o[0] - (lo[0] + hi[0]) / 2, o[1] - (lo[1] + hi[1]) / 2
        dx, dy = d[0][sl], d[1][sl]
        best = code = None
        c = ox * ox + oy * oy - r * r
        if c > 0:
            a = dx * dx + dy * dy
            b = ox * dx + oy * dy
            with np.errstate(invalid="ignore", divide="ignore"):
                ts = (-b - np.sqrt(b * b - a * c)) / a
            zs = o[2] + ts * d[2][sl]
            best, code = np.where((ts > 0) & (zs >= lo[2]) & (zs <= hi[2]), ts, np.float32(np.inf)), np.uint8(6)
        if o[2] > hi[2] or o[2] < lo[2]:
            top = o[2] > hi[2]
            tc = ((hi[2] if top else lo[2]) - o[2]) * inv[2][sl]
            px, py = ox + tc * dx, oy + tc * dy
            ok = (tc > 0) & (px * px + py * py <= r * r)
            cap = np.uint8(4 if top else 5)
            if best is None:
                best, code = np.where(ok, tc, np.float32(np.inf)), cap
            else:
                ok &= tc < best
                best, code = np.where(ok, tc, best), np.where(ok, cap, code)
        if best is None:
            return None
        return best, code, best < depth[sl]

    # ------------------------------------------------------------------ shading
    def _shade(self, o, d, depth, prim, code, fx, norm):
        shape = depth.shape
        t, prim, code, norm = depth.reshape(-1), prim.reshape(-1), code.reshape(-1), norm.reshape(-1)
        dx, dy, dz = (x.reshape(-1) for x in d)
        px, py, pz = o[0] + t * dx, o[1] + t * dy, o[2] + t * dz
        take = np.take  # with int64 indices: several times faster than fancy indexing with int32
        sh = self.shading
        band = (pz < sh.skirt_h).view(np.uint8) + 2 * ((pz > sh.rail[0]) & (pz < sh.rail[1])).view(np.uint8)
        mat = take(self.mat_table, (prim * 7 + code) * 3 + band)
        axis = code >> 1
        u = np.where(axis == 0, py, px)
        v = np.where(axis == 2, py, pz)
        cyl = np.flatnonzero(code == 6)
        if cyl.size:
            p = prim[cyl]
            ex, ey, r = px[cyl] - self.cyl_c[p, 0], py[cyl] - self.cyl_c[p, 1], self.cyl_r[p]
            u[cyl] = np.arctan2(ey, ex) * r
        # mip level: log2 of texels per pixel, from the distance along the ray and the incidence
        d_n = np.abs(np.where(axis == 0, dx, np.where(axis == 1, dy, dz)))
        foot = t * (norm * norm) / np.maximum(d_n, np.float32(_MIN_COS) * norm)
        with np.errstate(divide="ignore"):
            lv = np.log2(foot) + take(self.m_log_tpm, mat)
        lv = np.clip(lv + np.float32(0.5 - np.log2(fx)), 0, TEX_LEVELS - 1).astype(np.int64)
        col = ((u * take(self.m_su, mat) + take(self.m_ou, mat)).astype(np.int64) & (TILE - 1)) >> lv
        row = ((v * take(self.m_sv, mat) + take(self.m_ov, mat)).astype(np.int64) & (TILE - 1)) >> lv
        texel = take(self.texels, take(self.tex_base, take(self.m_tex, mat) + lv) + (row << (TILE_BITS - lv)) + col)
        channels = texel.view(np.uint8).reshape(-1, 4)
        key = (mat * 7 + code) * 256
        rgb = np.empty((t.size, 3), np.uint8)
        for c in range(3):
            np.take(self.lut[c], key + channels[:, c], out=rgb[:, c])
        if cyl.size:  # the look-up holds cylinder sides unshaded
            light, amb = self.shading.light, self.shading.ambient
            lam = amb + (1 - amb) * np.maximum((ex * light[0] + ey * light[1]) / r, 0)
            rgb[cyl] = (rgb[cyl] * lam[:, None]).astype(np.uint8)
        return rgb.reshape(*shape, 3)
