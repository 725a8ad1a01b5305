"""Tables I and II on the real scenes of ``data.real`` (stage ``eval_real``, one ``reports/real/<scene>.json``
each): the checked numbers, their headline in ``metrics.json`` and the README's section.

A scene's file (:func:`real_scene_metrics` checks it; the keyed form is what ``details.json`` keeps)::

    {"scene": name, "frames": int, "map_frames": int, "full_stride": int, "seconds": s,
     "recon": {"<weight>_<pe>": {"seen" | "full": {"psnr", "ssim", "lpips" | null, "psnr_over_oracle",
                                                   "depth_abs_m", "depth_abs_rel", ...}, ...},
               "oracle": {"seen" | "full": {"psnr", "ssim", "frames"}}},     # rnr.reporting.recon_table.recon_metrics
     "localization": {"<method>": {"e_dist": m, "e_ori": deg | null, "rr": fraction, "ms": ms | null, "frames"}},
     "gravity": {...}, "lpips_reason": "..."}          # optional extras
    # or, for a scene skipped under data.skip_bad_frames:
    {"scene": name, "skipped": "why"}

methods: rnr_map, rnr_map_pf, rnr_map_pp, rnr_map_pp_pf (Table II's correlation rows; ``rnr_map_pp`` the proposed
model) and map_centre (no image: every frame at the centre of the map's observed cells; no heading, so e_ori is
null, and no time).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rnr.errors import DataError
from rnr.reporting.inputs import fmt, mapping, number, numeric_extras
from rnr.reporting.localization_table import METHOD_LABELS as LOC_LABELS
from rnr.reporting.recon_table import BASELINE_METRICS, VARIANT_ORDER, baseline_markdown, table_markdown

REAL_DIR = "reports/real"
"""Where ``eval_real`` writes ``<scene>.json`` (a dep of the report stage)."""
CORRELATION_ROWS = ("rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf")
MAP_CENTRE = "map_centre"
REAL_METHODS = (*CORRELATION_ROWS, MAP_CENTRE)
METHOD_LABELS = {**{m: LOC_LABELS[m] for m in CORRELATION_ROWS}, MAP_CENTRE: "Map centre (no image)"}
RECON_HEADLINE = ("psnr", "ssim", "psnr_over_oracle", "depth_abs_m")
"""A real scene's Table I numbers in ``metrics.json``, per variant (Full set)."""
LOC_HEADLINE = {**{m: ("e_dist", "e_ori", "rr", "ms") for m in CORRELATION_ROWS}, MAP_CENTRE: ("e_dist", "rr")}
"""A real scene's Table II numbers in ``metrics.json``, per method (map_centre has no heading and no time)."""
_LOC_BOUNDS = {"e_dist": (0.0, None), "e_ori": (0.0, 180.0), "rr": (0.0, 1.0), "ms": (0.0, None)}


def real_scene_metrics(data: Any, path: Path | str) -> dict[str, Any]:
    """The checked numbers of one real scene's file (see the module's doc); errors name the file and key."""
    if not isinstance(data, dict):
        raise DataError(f"{path}: expected a JSON object at the top level, got {type(data).__name__}")
    if "skipped" in data:
        if not isinstance(data["skipped"], str):
            raise DataError(f"{path}: `skipped` must say why the scene was skipped")
        return {"skipped": data["skipped"]}
    out: dict[str, Any] = {k: int(number(data, k, path, "real", lo=1)) for k in ("frames", "map_frames", "full_stride")}
    recon = mapping(data, "recon", path, "real")
    checked: dict[str, Any] = {}
    for tag in VARIANT_ORDER:
        variant = mapping(recon, tag, path, "real.recon")
        checked[tag] = {}
        for subset in ("seen", "full"):
            entry = mapping(variant, subset, path, f"real.recon.{tag}")
            row = {m: number(entry, m, path, f"real.recon.{tag}.{subset}") for m in ("psnr", "ssim")}
            row.update({m: number(entry, m, path, f"real.recon.{tag}.{subset}", nullable=True)
                        for m in ("lpips", *BASELINE_METRICS) if m in entry or m == "lpips"})
            row.update(numeric_extras(entry, set(row)))
            checked[tag][subset] = row
        checked[tag].update(numeric_extras(variant, {"seen", "full"}))
    oracle = mapping(recon, "oracle", path, "real.recon")
    checked["oracle"] = {}
    for subset in ("seen", "full"):
        entry = mapping(oracle, subset, path, "real.recon.oracle")
        checked["oracle"][subset] = {m: number(entry, m, path, f"real.recon.oracle.{subset}") for m in ("psnr", "ssim")}
        checked["oracle"][subset].update(numeric_extras(entry, {"psnr", "ssim"}))
    out["recon"] = checked
    loc = mapping(data, "localization", path, "real")
    out["localization"] = {}
    for method in REAL_METHODS:
        entry = mapping(loc, method, path, "real.localization")
        row = {k: number(entry, k, path, f"real.localization.{method}", lo=lo, hi=hi,
                         nullable=k not in LOC_HEADLINE[method]) for k, (lo, hi) in _LOC_BOUNDS.items()}
        row.update(numeric_extras(entry, set(_LOC_BOUNDS)))
        out["localization"][method] = row
    out.update(numeric_extras(data, {"recon", "localization", *out}))
    return out


def real_headline(real: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """``metrics.json``'s ``real`` block: per evaluated scene ``recon.<variant>.full.<psnr|ssim|psnr_over_oracle|
    depth_abs_m>``, ``recon.oracle.full.psnr`` and ``localization.<method>.<key>`` (:data:`LOC_HEADLINE`); values
    that could not be measured (no sensor depth) are left out."""
    out: dict[str, Any] = {}
    for scene, r in real.items():
        if "skipped" in r:
            continue
        recon = {tag: {"full": {k: r["recon"][tag]["full"][k] for k in RECON_HEADLINE
                                if r["recon"][tag]["full"].get(k) is not None}} for tag in VARIANT_ORDER}
        recon["oracle"] = {"full": {"psnr": r["recon"]["oracle"]["full"]["psnr"]}}
        loc = {m: {k: r["localization"][m][k] for k in keys if r["localization"][m][k] is not None}
               for m, keys in LOC_HEADLINE.items()}
        out[scene] = {"recon": recon, "localization": loc}
    return out


def real_seconds(real: dict[str, dict[str, Any]]) -> float | None:
    """The ``eval_real`` stage's time: the sum over its scenes (None when none reports one)."""
    times = [r["seconds"] for r in real.values() if isinstance(r.get("seconds"), (int, float))]
    return float(sum(times)) if times else None


def real_figure_captions(scenes: list[str] | tuple[str, ...]) -> dict[str, str]:
    """Stem -> caption of the figures ``eval_real`` writes under ``reports/figures`` for each scene."""
    out = {}
    for scene in scenes:
        out[f"real_{scene}"] = (f"Real scene `{scene}`: ground truth, the oracle (each frame's mean colour), RNR-Map's "
                                f"and RNR-Map++'s renders of frames that did not build the map; the sensor's depth "
                                f"beside the rendered depths")
        out[f"real_{scene}_tracks"] = (f"Real scene `{scene}`: the true camera track and each method's estimates "
                                       f"over the RNR-Map++ map's observed cells (grey)")
    return out


def real_localization_markdown(loc: dict[str, dict[str, Any]]) -> str:
    """Table II on one real scene, ours only (the paper has no such row)."""
    rows = ["| Method | e_dist (m) ↓ | e_ori (°) ↓ | RR (%) ↑ | time (ms) ↓ |", "|:--|--:|--:|--:|--:|"]
    for method in REAL_METHODS:
        r = loc[method]
        rows.append(f"| {METHOD_LABELS[method]} | {fmt(r['e_dist'], 3)} | {fmt(r['e_ori'], 3)} | "
                    f"{fmt(r['rr'], 1, 100.0)} | {fmt(r['ms'], 1)} |")
    return "\n".join(rows) + "\n"


def _scene_markdown(scene: str, r: dict[str, Any], figures: list[str], lpips_reason: str) -> str:
    if "skipped" in r:
        return f"### `{scene}`\n\nSkipped (`data.skip_bad_frames: true`): {r['skipped']}\n"
    frames = r["localization"]["rnr_map"].get("frames", r["frames"])
    parts = [f"### `{scene}`\n",
             f"{r['frames']} frames, {r['map_frames']} of them (`resize.map_fraction`, uniformly sampled) build each "
             "variant's map; the world aligned z-up with the floor at z = 0 as `resize` aligns it (`up: auto`: "
             "gravity estimated).\n",
             "Table I (ours only: the paper has no such row):\n", table_markdown({"recon": r["recon"]}, lpips_reason,
                                                                                 paper=False),
             "Against each frame's mean colour (the oracle) and the sensor's depth:\n",
             baseline_markdown({"recon": r["recon"]}, "the scene"),
             f"Table II: every frame ({frames}) localized as one sequence with noisy odometry "
             f"(`eval_localization.odometry_noise_*`):\n", real_localization_markdown(r["localization"]),
             "Map centre: every frame placed at the centre of the map's observed cells, whatever it shows; it has no "
             "heading (e_ori n/a, not the prior's yaw) and takes no time. A method no better than it has learnt "
             "nothing of the scene beyond the map's extent.\n"]
    captions = real_figure_captions([scene])
    for name in figures:
        if Path(name).stem in captions:
            caption = captions[Path(name).stem]
            parts.append(f"**{caption}**\n\n![{caption}](figures/{name})\n")
    return "\n".join(parts)


def real_markdown(real: dict[str, dict[str, Any]], figures: list[str], lpips_reason: str = "") -> str:
    """The README's section on the real scenes: a count, then per scene its Tables I and II and its figures
    (``figures``: the PNG names under ``reports/figures`` that exist)."""
    skipped = [s for s, r in real.items() if "skipped" in r]
    head = (f"{len(real) - len(skipped)} of {len(real)} real scene{'s' if len(real) != 1 else ''} of `data.real` "
            f"evaluated with the pipeline's models (trained on the training scenes only)"
            + (f"; {len(skipped)} skipped (`data.skip_bad_frames`): " + ", ".join(f"`{s}`" for s in skipped)
               if skipped else "") + ".\n")
    return "\n".join([head, *(_scene_markdown(s, r, figures, lpips_reason) for s, r in real.items())])
