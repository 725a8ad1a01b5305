"""The plain-language reading of the results, generated from the numbers.

:func:`targets` checks the paper's claims (orderings, ratios and its headline numbers) against
ours; :func:`reading` writes short paragraphs comparing ours with the paper. Every sentence is
built from the metrics, so the text changes when the numbers do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from rnr.reporting.bench_table import PAPER_BENCH
from rnr.reporting.localization_table import PAPER_TABLE_II
from rnr.reporting.navigation_table import PAPER_TABLE_III
from rnr.reporting.real_bag_table import RR_TARGET as REAL_BAG_RR
from rnr.reporting.recon_table import PAPER_TABLE_I, VARIANT_LABELS, VARIANT_ORDER

REALTIME_HZ = 10.0  # "real time" here: at least 10 localizations per second (the paper: 29.6 Hz)
SEEN_FULL_DB = 0.5  # Seen and Full PSNR "consistent" (the paper: 0.007 dB apart)
ORACLE_MARGIN_DB = 5.0  # renders must beat each frame painted with its own mean colour by this much (Full PSNR)
RELATIVE_SHARE = 0.5
"""A relative claim (one of our numbers against another: a gain, a reduction, a difference, a speed-up) is met
only when our effect has the paper's sign and at least this share of its size."""
RELATIVE_NOTE = ("A relative claim (a gain, a reduction, a difference or a speed-up between two of our numbers) "
                 "counts as met only when our effect has the paper's sign and at least half its size (half its "
                 "dB, %, m or points; for a speed-up, half its factor on a log scale, i.e. at least the square root "
                 "of the paper's factor). A claim against a threshold or the paper's own figure compares the numbers "
                 "as printed: a tie at the printed precision counts as reaching it. n/a: a number is missing.")


@dataclass
class Target:
    """One claim of the paper checked on our numbers; ``met`` is None when a number is missing.

    ``key`` names the claim for the prose, ``why`` says (for a missed relative claim) which part fell short."""

    claim: str
    paper: str
    ours: str
    met: bool | None
    key: str = ""
    why: str = ""


def _psnr(recon: dict[str, Any], tag: str) -> float | None:
    return recon[tag]["full"]["psnr"]


def _paper_psnr(tag: str) -> float:
    return PAPER_TABLE_I[tag]["full"][0]


def _all(values: list[bool | None]) -> bool | None:
    return None if any(v is None for v in values) else all(values)


def _f(value: float | None, digits: int, unit: str = "", scale: float = 1.0) -> str:
    return "n/a" if value is None else f"{value * scale:.{digits}f}{unit}"


def _diff(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None else a - b


def _signed(value: float | None, unit: str, digits: int = 2) -> str:
    return "n/a" if value is None else f"{value:+.{digits}f}{unit}"


def _printed(value: float, digits: int, scale: float = 1.0) -> float:
    """``value * scale`` as printed with ``digits`` decimals (so -0.000 and 0.000 are one number)."""
    return float(f"{value * scale:.{digits}f}") + 0.0


def order(a: float | None, b: float | None, digits: int, scale: float = 1.0) -> int | None:
    """1, 0 or -1: ``a`` above, level with or below ``b`` as both are printed (``digits`` decimals of the value
    times ``scale``); None when one is missing. A tie at the printed precision is a tie."""
    if a is None or b is None:
        return None
    pa, pb = _printed(a, digits, scale), _printed(b, digits, scale)
    return 0 if pa == pb else (1 if pa > pb else -1)


def relative_met(ours: float | None, paper: float, log: bool = False) -> bool | None:
    """Whether our effect has the paper's sign and at least :data:`RELATIVE_SHARE` of its size (``log``: the
    effects are factors, compared on a log scale); None when ours is missing."""
    if ours is None:
        return None
    if log:
        if ours <= 0:
            return False
        ours, paper = math.log(ours), math.log(paper)
    return ours != 0 and (ours > 0) == (paper > 0) and abs(ours) >= RELATIVE_SHARE * abs(paper)


def _shortfall(ours: float | None, paper: float, text: str, paper_text: str, log: bool = False) -> str:
    """Why one part of a relative claim is missed ('' when it is met or unknown)."""
    if relative_met(ours, paper, log) is not False:
        return ""
    effect = (math.log(ours) if ours > 0 else -math.inf) if log else ours
    if effect == 0:
        return f"{text} is no change against the paper's {paper_text}"
    if (effect > 0) != ((math.log(paper) if log else paper) > 0):
        return f"{text} goes the other way from the paper's {paper_text}"
    return f"{text} is under half the paper's {paper_text}"


def _relative(key: str, claim: str, parts: list[tuple[str, float | None, float]], fmt_effect,
              log: bool = False, paper_text: str | None = None, ours_text: str | None = None) -> Target:
    """A relative claim over ``parts`` = (label, our effect, the paper's effect); met when every part is."""
    met = _all([relative_met(o, p, log) for _, o, p in parts])
    why = "; ".join(w for w in (_shortfall(o, p, (f"{label}: " if label else "") + fmt_effect(o), fmt_effect(p), log)
                                for label, o, p in parts) if w)
    paper = paper_text if paper_text is not None else " / ".join(fmt_effect(p) for _, _, p in parts)
    ours = ours_text if ours_text is not None else " / ".join(fmt_effect(o) for _, o, _ in parts)
    return Target(claim, paper, ours, met, key, why)


def compared_rr(metrics: dict[str, Any], a: str, b: str) -> tuple[float | None, float | None, str]:
    """RR of methods ``a`` and ``b`` on the same frames, and where: on the frames every method ran on when the
    report has them (``localization_common``; Loc-NeRF runs on fewer frames than the filters), else Table II's."""
    common = metrics.get("localization_common")
    if common and a in common["methods"] and b in common["methods"]:
        return (common["methods"][a]["rr"], common["methods"][b]["rr"],
                f"on the {common['frames']} frames every method ran on")
    loc = metrics["localization"]
    return loc[a]["rr"], loc[b]["rr"], ""


def _ratio(slow: float | None, fast: float | None) -> float | None:
    return None if slow is None or not fast else slow / fast


PE_PAIRS = [("false_true", "false_false"), ("true_true", "true_false")]
WEIGHT_PAIRS = [("true_false", "false_false"), ("true_true", "false_true")]
PAIR_LABELS = {"pe": ("without the weighted map", "with it"), "weight": ("without PE", "with PE")}


def _reduction(before: float | None, after: float | None) -> float | None:
    return None if before is None or after is None or before == 0 else 1.0 - after / before


def _hz(ms: float | None) -> float | None:
    return None if not ms else 1000.0 / ms


def _reaches(ours: float | None, paper: float, digits: int, scale: float = 1.0) -> bool | None:
    """Ours at or above ``paper`` as printed (a tie at the printed precision reaches it)."""
    o = order(ours, paper, digits, scale)
    return None if o is None else o >= 0


def _db(x: float | None) -> str:
    return _signed(x, " dB")


def _metres(x: float | None) -> str:
    return _signed(x, " m", 3)


def _points(x: float | None) -> str:
    return _signed(None if x is None else 100 * x, " points", 1)


def _times(x: float | None) -> str:
    return _f(x, 1, "×")


def targets(metrics: dict[str, Any], proposed: str = "true_true") -> list[Target]:
    """The paper's claims, each with the paper's figure, ours and whether ours meets it (relative claims: the
    paper's sign and at least half its size, :data:`RELATIVE_SHARE`)."""
    out: list[Target] = []
    if "recon" in metrics:
        r = metrics["recon"]
        for key, claim, pairs in (("pe_psnr", "PE raises Full PSNR (without / with the weighted map)", PE_PAIRS),
                                  ("weight_psnr", "The weighted map raises Full PSNR (without / with PE)",
                                   WEIGHT_PAIRS)):
            labels = PAIR_LABELS[key.split("_")[0]]
            parts = [(label, _diff(_psnr(r, a), _psnr(r, b)), _paper_psnr(a) - _paper_psnr(b))
                     for label, (a, b) in zip(labels, pairs, strict=True)]
            out.append(_relative(key, claim, parts, _db))
        scores = {t: _psnr(r, t) for t in VARIANT_ORDER if isinstance(r.get(t), dict) and "full" in r[t]}
        best = max((t for t in scores if scores[t] is not None), key=lambda t: scores[t], default=None)
        out.append(Target("Weight + PE renders best (Full PSNR)", VARIANT_LABELS["true_true"],
                          VARIANT_LABELS.get(best, "n/a"), None if best is None else best == "true_true", "best"))
        seen, full = r[proposed]["seen"]["psnr"], r[proposed]["full"]["psnr"]
        gap = None if seen is None or full is None else abs(seen - full)
        within = order(gap, SEEN_FULL_DB, 3)
        out.append(Target(f"Seen and Full PSNR agree within {SEEN_FULL_DB} dB (proposed model)",
                          f"{abs(PAPER_TABLE_I[proposed]['seen'][0] - PAPER_TABLE_I[proposed]['full'][0]):.3f} dB",
                          _f(gap, 3, " dB"), None if within is None else within <= 0, "seen_full"))
        out.append(Target("The proposed model reaches the paper's Full PSNR", f"{_paper_psnr(proposed):.2f} dB",
                          _f(full, 2, " dB"), _reaches(full, _paper_psnr(proposed), 2), "full_psnr"))
        if "oracle" in r:
            over = r[proposed]["full"].get("psnr_over_oracle")
            out.append(Target(f"Renders beat each frame's mean colour by {ORACLE_MARGIN_DB:g} dB (Full PSNR, proposed "
                              "model)", "— (not in the paper: this project's bar for a map that carries the scene)",
                              _db(over), None if over is None else over >= ORACLE_MARGIN_DB, "over_oracle"))
    if "localization" in metrics:
        loc, p = metrics["localization"], PAPER_TABLE_II
        parts = [(label, None if (x := _reduction(loc[a]["e_dist"], loc[a + "_pf"]["e_dist"])) is None else -x,
                  -_reduction(p[a]["e_dist"], p[a + "_pf"]["e_dist"]))
                 for label, a in (("RNR-Map", "rnr_map"), ("RNR-Map++", "rnr_map_pp"))]
        out.append(_relative("pf_e_dist", "The particle filter lowers e_dist (RNR-Map / RNR-Map++)", parts,
                             lambda x: _signed(None if x is None else 100 * x, " %", 1)))
        parts = [(label, _diff(loc[b]["e_dist"], loc[a]["e_dist"]), p[b]["e_dist"] - p[a]["e_dist"])
                 for label, a, b in (("without PF", "rnr_map", "rnr_map_pp"),
                                     ("with PF", "rnr_map_pf", "rnr_map_pp_pf"))]
        out.append(_relative(
            "pp_e_dist", "RNR-Map++ localizes more accurately than RNR-Map (e_dist, without / with PF)", parts,
            _metres,
            paper_text=f"{p['rnr_map_pp']['e_dist']:.3f} < {p['rnr_map']['e_dist']:.3f}, "
                       f"{p['rnr_map_pp_pf']['e_dist']:.3f} < {p['rnr_map_pf']['e_dist']:.3f} m",
            ours_text=f"{_f(loc['rnr_map_pp']['e_dist'], 3)} vs {_f(loc['rnr_map']['e_dist'], 3)}, "
                      f"{_f(loc['rnr_map_pp_pf']['e_dist'], 3)} vs {_f(loc['rnr_map_pf']['e_dist'], 3)} m"))
        rr = loc["rnr_map_pp_pf"]["rr"]
        out.append(Target("RNR-Map++ w/ PF reaches the paper's RR", f"{100 * p['rnr_map_pp_pf']['rr']:.1f} %",
                          _f(rr, 1, " %", 100.0), _reaches(rr, p["rnr_map_pp_pf"]["rr"], 1, 100.0), "rr"))
        ln_rr, pf_rr, where = compared_rr(metrics, "loc_nerf", "rnr_map_pp_pf")
        out.append(_relative(
            "loc_nerf_rr", f"Loc-NeRF is less robust than RNR-Map++ w/ PF (RR{', ' + where if where else ''})",
            [("", _diff(ln_rr, pf_rr), p["loc_nerf"]["rr"] - p["rnr_map_pp_pf"]["rr"])], _points,
            paper_text=f"{100 * p['loc_nerf']['rr']:.1f} % < {100 * p['rnr_map_pp_pf']['rr']:.1f} %",
            ours_text=f"{_f(ln_rr, 1, ' %', 100.0)} vs {_f(pf_rr, 1, ' %', 100.0)}"))
        rate = _hz(loc["rnr_map_pp_pf"]["ms"])
        out.append(Target(f"RNR-Map++ w/ PF runs in real time (≥ {REALTIME_HZ:.0f} Hz)",
                          f"{1000 / p['rnr_map_pp_pf']['ms']:.1f} Hz", _f(rate, 1, " Hz"),
                          _reaches(rate, REALTIME_HZ, 1), "realtime"))
    if "bench" in metrics:
        b = metrics["bench"]
        out.append(_relative("loc_nerf_speed", "Loc-NeRF is slower than RNR-Map++ w/ PF (time ratio, same frame)",
                             [("", b["loc_nerf_ratio"], PAPER_BENCH["loc_nerf_ratio"])], _times, log=True))
        rate = _hz(b["f_reg_ms"])
        out.append(Target(f"F_reg registers frames in real time (≥ {REALTIME_HZ:.0f} Hz)",
                          f"{1000 / PAPER_BENCH['f_reg_ms']:.1f} Hz", _f(rate, 1, " Hz"),
                          _reaches(rate, REALTIME_HZ, 1), "f_reg_realtime"))
    if "navigation" in metrics:
        nav, p3 = metrics["navigation"], PAPER_TABLE_III
        ours_t, base_t = nav["rnr_nav"]["total"], nav["rnr_map_optim"]["total"]
        out.append(_relative(
            "nav_success", "RNR-Nav succeeds more often than RNR-Map w/ Optim. (total)",
            [("", ours_t["success"] - base_t["success"], _share(p3["rnr_nav"]["total"]) -
              _share(p3["rnr_map_optim"]["total"]))], _points,
            paper_text=f"{p3['rnr_nav']['total'][0]}/{p3['rnr_nav']['total'][1]} vs "
                       f"{p3['rnr_map_optim']['total'][0]}/{p3['rnr_map_optim']['total'][1]}",
            ours_text=f"{ours_t['k']}/{ours_t['n']} vs {base_t['k']}/{base_t['n']}"))
        paper_total = _share(p3["rnr_nav"]["total"])
        out.append(Target("RNR-Nav reaches the paper's total success rate", f"{100 * paper_total:.1f} %",
                          f"{100 * ours_t['success']:.1f} %", _reaches(ours_t["success"], paper_total, 1, 100.0),
                          "nav_total"))
        a, c = nav["rnr_nav"]["loc_ms"], nav["rnr_map_optim"]["loc_ms"]
        paper_ratio = p3["rnr_map_optim"]["loc_ms"] / p3["rnr_nav"]["loc_ms"]
        out.append(_relative(
            "nav_speed", "RNR-Nav localizes faster than optimisation while navigating",
            [("", _ratio(c, a), paper_ratio)], _times, log=True,
            paper_text=f"{p3['rnr_nav']['loc_ms']:.1f} vs {p3['rnr_map_optim']['loc_ms']:.0f} ms ({paper_ratio:.1f}×)",
            ours_text=f"{_f(a, 1)} vs {_f(c, 1)} ms ({_times(_ratio(c, a))})"))
    if "real_bag" in metrics:
        rr = metrics["real_bag"]["rnr_map_pp_pf"]["rr"]
        out.append(Target(f"RNR-Map++ w/ PF localizes along a real robot log (RR ≥ {100 * REAL_BAG_RR:.0f} %)",
                          "— (not in the paper: this project's bar on the HoloLens office as a ROS 2 bag)",
                          _f(rr, 1, " %", 100.0), _reaches(rr, REAL_BAG_RR, 1, 100.0), "real_bag_rr"))
    return out


def targets_markdown(items: list[Target]) -> str:
    """The claims as a Markdown table with met / missed, and the rule that decides them."""
    mark = {True: "met", False: "**missed**", None: "n/a"}
    rows = ["| claim of the paper | paper | ours | |", "|:--|--:|--:|:-:|"]
    rows += [f"| {t.claim} | {t.paper} | {t.ours} | {mark[t.met]} |" for t in items]
    return "\n".join(rows) + f"\n\n{RELATIVE_NOTE}\n"


def _verdict(t: Target) -> str:
    """A missed claim's verdict for the prose, from the same check as the claims table."""
    return "the paper's claim is missed here" + (f" ({t.why})" if t.why else "")


def _cmp(ours: float, paper: float, unit: str, digits: int, higher: str = "above", lower: str = "below",
         diff_unit: str | None = None) -> str:
    """'<|ours - paper|><diff_unit> above/below the paper's <paper><unit>' (percentages differ in points); numbers
    that print alike are on par (:func:`order`)."""
    o = order(ours, paper, digits)
    if o == 0:
        return f"on par with the paper's {paper:.{digits}f}{unit}"
    gap = abs(ours - paper)
    if round(gap, digits) == 0:  # they print apart by one last digit: say so rather than "0.00 above"
        gap = abs(_printed(ours, digits) - _printed(paper, digits))
    gap_unit = unit if diff_unit is None else diff_unit
    return f"{gap:.{digits}f}{gap_unit} {higher if o > 0 else lower} the paper's {paper:.{digits}f}{unit}"


def _pct_cmp(ours: float, paper: float) -> str:
    """Fractions compared as percentages, their gap in percentage points."""
    return _cmp(100 * ours, 100 * paper, " %", 1, diff_unit=" points")


def _setting(data: dict[str, dict[str, Any]] | None, profile: str) -> str:
    if not data:
        return f"Profile `{profile}`."
    sources = {s.get("source") for s in data.values()}
    test = data.get("test", {})
    n = test.get("scenes", "?")
    source = {"scannet": "ScanNet", "synthetic": "synthetic"}.get(test.get("source"), test.get("source", "?"))
    where = f"{n} {source} test scene{'' if n == 1 else 's'}"
    if sources == {"scannet"}:
        return (f"Profile `{profile}`: Tables I-II come from {where}, the paper's setting (it used the 100 official "
                "ScanNet test scenes); navigation runs in simulated environments, the paper's on a real robot.")
    return (f"Profile `{profile}`: Tables I-II come from {where}, navigation from simulated environments; the "
            "paper's numbers come from ScanNet and a real Jackal, so the orderings and ratios are the comparable "
            "part, the absolute values are not.")


def _by_key(items: list[Target]) -> dict[str, Target]:
    return {t.key: t for t in items if t.key}


def _with(text: str, t: Target | None) -> str:
    """``text``, then, where the claims table says the claim is missed, that verdict and why (a met claim agrees
    with the text already: our effect has the paper's sign)."""
    return f"{text}: {_verdict(t)}" if t is not None and t.met is False else text


def _recon_paragraph(r: dict[str, Any], proposed: str, claims: dict[str, Target]) -> str:
    full = _psnr(r, proposed)
    text = f"Reconstruction: the proposed model, {VARIANT_LABELS[proposed]}, renders the Full set at "
    text += "n/a" if full is None else f"{full:.2f} dB PSNR, {_cmp(full, _paper_psnr(proposed), ' dB', 2)}"
    effects = []
    for key, what, labels in (("pe_psnr", "PE", PAIR_LABELS["pe"]),
                              ("weight_psnr", "the weighted map", PAIR_LABELS["weight"])):
        t = claims.get(key)
        if t is not None and t.met is not None:  # the claims table's numbers, and its verdict
            verb = "raises" if t.met else "changes"
            effects.append(_with(f"{what} {verb} Full PSNR by {t.ours} ({labels[0]} / {labels[1]}; paper: "
                                 f"{t.paper})", t))
    if effects:
        joined = "; ".join(effects)
        text += ". " + joined[0].upper() + joined[1:]
    scores = {t: _psnr(r, t) for t in PAPER_TABLE_I if _psnr(r, t) is not None}
    if scores:
        best = max(scores, key=scores.get)
        text += (f"; the best variant here is {VARIANT_LABELS[best]}"
                 + (", as in the paper." if best == "true_true" else f" (paper: {VARIANT_LABELS['true_true']})."))
    else:
        text += "."
    return text


def _accuracy(ours: float, base: float) -> str:
    o = order(ours, base, 3)
    return "as accurate as" if o == 0 else ("more accurate than" if o < 0 else "less accurate than")


def _loc_paragraph(metrics: dict[str, Any], claims: dict[str, Target]) -> str:
    p = PAPER_TABLE_II
    loc, bench = metrics["localization"], metrics.get("bench")
    a, b = loc["rnr_map_pp"], loc["rnr_map_pp_pf"]
    parts = []
    red = _reduction(a["e_dist"], b["e_dist"])
    if red is not None:
        o = order(a["e_dist"], b["e_dist"], 3)
        verb = {1: "falls", 0: "stays", -1: "rises"}[o]
        text = (f"with the particle filter RNR-Map++'s mean distance error {verb} from {a['e_dist']:.3f} m to "
                f"{b['e_dist']:.3f} m ({-100 * red:+.1f} %; paper: "
                f"{-100 * _reduction(p['rnr_map_pp']['e_dist'], p['rnr_map_pp_pf']['e_dist']):+.1f} %)")
        parts.append(_with(text, claims.get("pf_e_dist")))
    if b["rr"] is not None:
        parts.append(f"its RR is {100 * b['rr']:.1f} %, {_pct_cmp(b['rr'], p['rnr_map_pp_pf']['rr'])}")
    base = loc["rnr_map_pf"]["e_dist"]
    if base is not None and b["e_dist"] is not None:
        parts.append(_with(f"with the filter, RNR-Map++ is {_accuracy(b['e_dist'], base)} RNR-Map "
                           f"({b['e_dist']:.3f} vs {base:.3f} m; paper: {p['rnr_map_pp_pf']['e_dist']:.3f} vs "
                           f"{p['rnr_map_pf']['e_dist']:.3f} m)", claims.get("pp_e_dist")))
    ln = loc["loc_nerf"]
    ln_rr, pf_rr, frames = compared_rr(metrics, "loc_nerf", "rnr_map_pp_pf")
    if ln_rr is not None and pf_rr is not None:
        o = order(ln_rr, pf_rr, 1, 100.0)
        where = {-1: "below", 0: "level with", 1: "above"}[o]
        lead = f"{frames}, Loc-NeRF" if frames else "Loc-NeRF"
        ours = f"ours ({100 * pf_rr:.1f} %)" if frames else "ours"
        parts.append(_with(f"{lead} reaches RR {100 * ln_rr:.1f} % (paper: {100 * p['loc_nerf']['rr']:.1f} %), "
                           f"{where} {ours}", claims.get("loc_nerf_rr")))
    if b["ms"]:
        rate = 1000 / b["ms"]
        mark = "within" if _reaches(rate, REALTIME_HZ, 1) else "short of"
        parts.append(f"ours takes {b['ms']:.1f} ms per frame ({rate:.1f} Hz; paper: {p['rnr_map_pp_pf']['ms']:.1f} ms, "
                     f"{1000 / p['rnr_map_pp_pf']['ms']:.1f} Hz), {mark} the {REALTIME_HZ:.0f} Hz real-time mark")
    ratio = None if bench is None else bench.get("loc_nerf_ratio")
    if ln["ms"] and ratio is not None:  # the speed ratio of the timing table and the claims, not Table II's
        parts.append(_with(f"Loc-NeRF takes {ln['ms']:.0f} ms per frame here; timed against ours on the same frame "
                           f"(the timing table) it takes {_times(ratio)} our time (paper: "
                           f"{_times(PAPER_BENCH['loc_nerf_ratio'])})", claims.get("loc_nerf_speed")))
    elif ln["ms"]:
        parts.append(f"Loc-NeRF takes {ln['ms']:.0f} ms per frame")
    cl = loc.get("rnr_map_pp_pf_cluster")
    if cl and cl["rr"] is not None and b["rr"] is not None:
        parts.append(f"beyond the paper, reading the same filter out as its heaviest cluster (as ROS AMCL does) "
                     f"instead of eq. 9's mean of all particles gives e_dist {cl['e_dist']:.3f} m and RR "
                     f"{100 * cl['rr']:.1f} % (mean: {b['e_dist']:.3f} m, {100 * b['rr']:.1f} %)")
    return ("Localization: " + "; ".join(parts) + ".") if parts else ""


def _share(counts: tuple[int, int]) -> float:
    return counts[0] / counts[1]


def _nav_paragraph(nav: dict[str, Any], claims: dict[str, Target]) -> str:
    p = PAPER_TABLE_III
    ours, base = nav["rnr_nav"], nav["rnr_map_optim"]
    t, bt = ours["total"], base["total"]
    text = (f"Navigation: RNR-Nav reaches the goal in {t['k']} of {t['n']} episodes ({100 * t['success']:.1f} %, "
            f"{_pct_cmp(t['success'], p['rnr_nav']['total'][0] / p['rnr_nav']['total'][1])}), "
            f"RNR-Map w/ Optim. in {bt['k']} of {bt['n']} ({100 * bt['success']:.1f} %; paper: "
            f"{100 * _share(p['rnr_map_optim']['total']):.1f} %)")
    o = order(t["success"], bt["success"], 1, 100.0)
    gap = 100 * abs(t["success"] - bt["success"])
    text += {1: f", so ours is ahead by {gap:.1f} points", 0: ", so ours is not ahead: a tie",
             -1: f", so ours is behind by {gap:.1f} points"}[o]
    if o > 0:  # ahead; by less than half the paper's margin, the claims table says missed, and so does this
        text = _with(text, claims.get("nav_success"))
    lab, cor = ours["laboratory"]["success"], ours["corridor"]["success"]
    harder = {-1: "harder than", 0: "as hard as", 1: "easier than"}[order(cor, lab, 1, 100.0)]
    text += (f". The corridor is {harder} the laboratory for RNR-Nav "
             f"({100 * cor:.1f} % vs {100 * lab:.1f} %; paper: {100 * _share(p['rnr_nav']['corridor']):.1f} % vs "
             f"{100 * _share(p['rnr_nav']['laboratory']):.1f} %)")
    if ours["loc_ms"] and base["loc_ms"]:
        ratio = base["loc_ms"] / ours["loc_ms"]
        paper_ratio = p["rnr_map_optim"]["loc_ms"] / p["rnr_nav"]["loc_ms"]
        text += _with(f". Its localization takes {ours['loc_ms']:.1f} ms per step, "
                      + (f"{ratio:.1f}× faster than" if ratio >= 1 else f"{1 / ratio:.1f}× slower than")
                      + f" optimisation's {base['loc_ms']:.1f} ms (paper: {p['rnr_nav']['loc_ms']:.1f} vs "
                      f"{p['rnr_map_optim']['loc_ms']:.0f} ms, {paper_ratio:.1f}×)", claims.get("nav_speed"))
    if "map_centre" in nav:
        mc = nav["map_centre"]["total"]
        side = {m: {1: "above", 0: "level with", -1: "below"}[order(r["success"], mc["success"], 1, 100.0)]
                for m, r in (("ours", t), ("optim", bt))}
        text += (f". An agent that ignores the goal image and stops at the landmark nearest the map's centre would "
                 f"reach {mc['k']} of {mc['n']} ({100 * mc['success']:.1f} %): RNR-Nav is {side['ours']} it, "
                 f"RNR-Map w/ Optim. {side['optim']} it")
    if "rnr_nav_check" in nav:
        c = nav["rnr_nav_check"]
        text += (f". Beyond the paper, RNR-Nav + goal check (the goal pose chosen among the heatmap's modes by "
                 f"how the goal depth fits the occupancy map and how much of the goal image the mapping drive's "
                 f"keyframes confirm, and the filter weighing each frame's depth on the occupancy map too) "
                 f"reaches the goal in {c['total']['k']} of {c['total']['n']} episodes "
                 f"(laboratory {c['laboratory']['k']}/{c['laboratory']['n']}, corridor "
                 f"{c['corridor']['k']}/{c['corridor']['n']}) at {_f(c['loc_ms'], 1)} ms per step")
    return text + "."


def _bench_paragraph(b: dict[str, Any]) -> str:
    if b["f_reg_ms"] is None:
        return ""
    return (f"Timing: F_reg takes {b['f_reg_ms']:.1f} ms per frame ({1000 / b['f_reg_ms']:.1f} Hz), "
            f"{_cmp(b['f_reg_ms'], PAPER_BENCH['f_reg_ms'], ' ms', 1, 'more than', 'less than')}.")


def reading(metrics: dict[str, Any], proposed: str = "true_true", profile: str = "default",
            data: dict[str, dict[str, Any]] | None = None) -> str:
    """Short paragraphs (Markdown) reading the numbers against the paper and its claims; every verdict in them is
    the claims table's (:func:`targets`)."""
    items = targets(metrics, proposed)
    claims = _by_key(items)
    met = [t for t in items if t.met is True]
    missed = [t for t in items if t.met is False]
    paras = [_setting(data, profile)]
    summary = f"{len(met)} of {len(items)} of the paper's claims checked here hold"
    if missed:
        summary += "; missed: " + "; ".join(t.claim for t in missed)
    unknown = len(items) - len(met) - len(missed)
    if unknown:
        summary += f"; {unknown} could not be checked (numbers missing)"
    paras.append(summary + ".")
    if "recon" in metrics:
        paras.append(_recon_paragraph(metrics["recon"], proposed, claims))
    if "localization" in metrics:
        paras.append(_loc_paragraph(metrics, claims))
    if "navigation" in metrics:
        paras.append(_nav_paragraph(metrics["navigation"], claims))
    if "bench" in metrics:
        paras.append(_bench_paragraph(metrics["bench"]))
    return "\n\n".join(p for p in paras if p) + "\n"
