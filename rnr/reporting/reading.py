"""The plain-language reading of the results, generated from the numbers.

:func:`targets` checks the paper's claims (orderings, ratios and its headline numbers) against
ours; :func:`reading` writes short paragraphs comparing ours with the paper. Every sentence is
built from the metrics, so the text changes when the numbers do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rnr.reporting.bench_table import PAPER_BENCH
from rnr.reporting.localization_table import PAPER_TABLE_II
from rnr.reporting.navigation_table import PAPER_TABLE_III
from rnr.reporting.recon_table import PAPER_TABLE_I, VARIANT_LABELS

REALTIME_HZ = 10.0  # "real time" here: at least 10 localizations per second (the paper: 29.6 Hz)
SEEN_FULL_DB = 0.5  # Seen and Full PSNR "consistent" (the paper: 0.007 dB apart)


@dataclass
class Target:
    """One claim of the paper checked on our numbers; ``met`` is None when a number is missing."""

    claim: str
    paper: str
    ours: str
    met: bool | None


def _psnr(recon: dict[str, Any], tag: str) -> float | None:
    return recon[tag]["full"]["psnr"]


def _paper_psnr(tag: str) -> float:
    return PAPER_TABLE_I[tag]["full"][0]


def _all(values: list[bool | None]) -> bool | None:
    return None if any(v is None for v in values) else all(values)


def _gt(a: float | None, b: float | None) -> bool | None:
    return None if a is None or b is None else a > b


def _f(value: float | None, digits: int, unit: str = "", scale: float = 1.0) -> str:
    return "n/a" if value is None else f"{value * scale:.{digits}f}{unit}"


def _diff(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None else a - b


def _signed(value: float | None, unit: str, digits: int = 2) -> str:
    return "n/a" if value is None else f"{value:+.{digits}f}{unit}"


def _mean_gain(recon: dict[str, Any], pairs: list[tuple[str, str]], paper: bool = False) -> float | None:
    get = (lambda t: _paper_psnr(t)) if paper else (lambda t: _psnr(recon, t))
    gains = [None if get(a) is None or get(b) is None else get(a) - get(b) for a, b in pairs]
    return None if any(g is None for g in gains) else sum(gains) / len(gains)


PE_PAIRS = [("false_true", "false_false"), ("true_true", "true_false")]
WEIGHT_PAIRS = [("true_false", "false_false"), ("true_true", "false_true")]


def _reduction(before: float | None, after: float | None) -> float | None:
    return None if before is None or after is None or before == 0 else 1.0 - after / before


def targets(metrics: dict[str, Any], proposed: str = "true_true") -> list[Target]:
    """The paper's claims, each with the paper's figure, ours and whether ours meets it."""
    out: list[Target] = []
    if "recon" in metrics:
        r = metrics["recon"]
        for claim, pairs in (("PE raises Full PSNR (without / with the weighted map)", PE_PAIRS),
                             ("The weighted map raises Full PSNR (without / with PE)", WEIGHT_PAIRS)):
            paper = " / ".join(f"{_paper_psnr(a) - _paper_psnr(b):+.2f} dB" for a, b in pairs)
            ours = " / ".join(_signed(_diff(_psnr(r, a), _psnr(r, b)), " dB") for a, b in pairs)
            out.append(Target(claim, paper, ours, _all([_gt(_psnr(r, a), _psnr(r, b)) for a, b in pairs])))
        scores = {t: _psnr(r, t) for t in r if isinstance(r[t], dict) and "full" in r[t]}
        best = max((t for t in scores if scores[t] is not None), key=lambda t: scores[t], default=None)
        out.append(Target("Weight + PE renders best (Full PSNR)", VARIANT_LABELS["true_true"],
                          VARIANT_LABELS.get(best, "n/a"), None if best is None else best == "true_true"))
        seen, full = r[proposed]["seen"]["psnr"], r[proposed]["full"]["psnr"]
        gap = None if seen is None or full is None else abs(seen - full)
        out.append(Target(f"Seen and Full PSNR agree within {SEEN_FULL_DB} dB (proposed model)",
                          f"{abs(PAPER_TABLE_I[proposed]['seen'][0] - PAPER_TABLE_I[proposed]['full'][0]):.3f} dB",
                          _f(gap, 3, " dB"), None if gap is None else gap < SEEN_FULL_DB))
        out.append(Target("The proposed model reaches the paper's Full PSNR", f"{_paper_psnr(proposed):.2f} dB",
                          _f(full, 2, " dB"), None if full is None else full >= _paper_psnr(proposed)))
    if "localization" in metrics:
        loc, p = metrics["localization"], PAPER_TABLE_II
        red = [_reduction(loc[a]["e_dist"], loc[a + "_pf"]["e_dist"]) for a in ("rnr_map", "rnr_map_pp")]
        paper_red = [_reduction(p[a]["e_dist"], p[a + "_pf"]["e_dist"]) for a in ("rnr_map", "rnr_map_pp")]
        out.append(Target("The particle filter lowers e_dist (RNR-Map / RNR-Map++)",
                          " / ".join(_signed(-100 * x, " %", 1) for x in paper_red),
                          " / ".join(_signed(None if x is None else -100 * x, " %", 1) for x in red),
                          _all([None if x is None else x > 0 for x in red])))
        out.append(Target("RNR-Map++ localizes more accurately than RNR-Map (e_dist, without / with PF)",
                          f"{p['rnr_map_pp']['e_dist']:.3f} < {p['rnr_map']['e_dist']:.3f}, "
                          f"{p['rnr_map_pp_pf']['e_dist']:.3f} < {p['rnr_map_pf']['e_dist']:.3f} m",
                          f"{_f(loc['rnr_map_pp']['e_dist'], 3)} vs {_f(loc['rnr_map']['e_dist'], 3)}, "
                          f"{_f(loc['rnr_map_pp_pf']['e_dist'], 3)} vs {_f(loc['rnr_map_pf']['e_dist'], 3)} m",
                          _all([_gt(loc["rnr_map"]["e_dist"], loc["rnr_map_pp"]["e_dist"]),
                                _gt(loc["rnr_map_pf"]["e_dist"], loc["rnr_map_pp_pf"]["e_dist"])])))
        rr = loc["rnr_map_pp_pf"]["rr"]
        out.append(Target("RNR-Map++ w/ PF reaches the paper's RR", f"{100 * p['rnr_map_pp_pf']['rr']:.1f} %",
                          _f(rr, 1, " %", 100.0), None if rr is None else rr >= p["rnr_map_pp_pf"]["rr"]))
        out.append(Target("Loc-NeRF is less robust than RNR-Map++ w/ PF (RR)",
                          f"{100 * p['loc_nerf']['rr']:.1f} % < {100 * p['rnr_map_pp_pf']['rr']:.1f} %",
                          f"{_f(loc['loc_nerf']['rr'], 1, ' %', 100.0)} vs {_f(rr, 1, ' %', 100.0)}",
                          _gt(rr, loc["loc_nerf"]["rr"])))
        ms = loc["rnr_map_pp_pf"]["ms"]
        out.append(Target(f"RNR-Map++ w/ PF runs in real time (≥ {REALTIME_HZ:.0f} Hz)",
                          f"{1000 / p['rnr_map_pp_pf']['ms']:.1f} Hz", _f(None if not ms else 1000 / ms, 1, " Hz"),
                          None if not ms else 1000 / ms >= REALTIME_HZ))
    if "bench" in metrics:
        b = metrics["bench"]
        out.append(Target("Loc-NeRF is slower than RNR-Map++ w/ PF (time ratio > 1)",
                          f"{PAPER_BENCH['loc_nerf_ratio']:.1f}×", _f(b["loc_nerf_ratio"], 1, "×"),
                          None if b["loc_nerf_ratio"] is None else b["loc_nerf_ratio"] > 1))
        out.append(Target(f"F_reg registers frames in real time (≥ {REALTIME_HZ:.0f} Hz)",
                          f"{1000 / PAPER_BENCH['f_reg_ms']:.1f} Hz",
                          _f(None if not b["f_reg_ms"] else 1000 / b["f_reg_ms"], 1, " Hz"),
                          None if not b["f_reg_ms"] else 1000 / b["f_reg_ms"] >= REALTIME_HZ))
    if "navigation" in metrics:
        nav, p3 = metrics["navigation"], PAPER_TABLE_III
        ours_t, base_t = nav["rnr_nav"]["total"], nav["rnr_map_optim"]["total"]
        out.append(Target("RNR-Nav succeeds more often than RNR-Map w/ Optim. (total)",
                          f"{p3['rnr_nav']['total'][0]}/{p3['rnr_nav']['total'][1]} vs "
                          f"{p3['rnr_map_optim']['total'][0]}/{p3['rnr_map_optim']['total'][1]}",
                          f"{ours_t['k']}/{ours_t['n']} vs {base_t['k']}/{base_t['n']}",
                          ours_t["success"] > base_t["success"]))
        paper_total = p3["rnr_nav"]["total"][0] / p3["rnr_nav"]["total"][1]
        out.append(Target("RNR-Nav reaches the paper's total success rate", f"{100 * paper_total:.1f} %",
                          f"{100 * ours_t['success']:.1f} %", ours_t["success"] >= paper_total))
        a, c = nav["rnr_nav"]["loc_ms"], nav["rnr_map_optim"]["loc_ms"]
        out.append(Target("RNR-Nav localizes faster than optimisation while navigating",
                          f"{p3['rnr_nav']['loc_ms']:.1f} vs {p3['rnr_map_optim']['loc_ms']:.0f} ms",
                          f"{_f(a, 1)} vs {_f(c, 1)} ms", _gt(c, a)))
    return out


def targets_markdown(items: list[Target]) -> str:
    """The claims as a Markdown table with met / missed."""
    mark = {True: "met", False: "**missed**", None: "n/a"}
    rows = ["| claim of the paper | paper | ours | |", "|:--|--:|--:|:-:|"]
    rows += [f"| {t.claim} | {t.paper} | {t.ours} | {mark[t.met]} |" for t in items]
    return "\n".join(rows) + "\n"


def _cmp(ours: float, paper: float, unit: str, digits: int, higher: str = "above", lower: str = "below",
         diff_unit: str | None = None) -> str:
    """'<|ours - paper|><diff_unit> above/below the paper's <paper><unit>' (percentages differ in points)."""
    diff = ours - paper
    if round(diff, digits) == 0:
        return f"on par with the paper's {paper:.{digits}f}{unit}"
    gap_unit = unit if diff_unit is None else diff_unit
    return f"{abs(diff):.{digits}f}{gap_unit} {higher if diff > 0 else lower} the paper's {paper:.{digits}f}{unit}"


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


def _recon_paragraph(r: dict[str, Any], proposed: str) -> str:
    full = _psnr(r, proposed)
    text = f"Reconstruction: the proposed model, {VARIANT_LABELS[proposed]}, renders the Full set at "
    text += "n/a" if full is None else f"{full:.2f} dB PSNR, {_cmp(full, _paper_psnr(proposed), ' dB', 2)}"
    pe, w = _mean_gain(r, PE_PAIRS), _mean_gain(r, WEIGHT_PAIRS)
    pe_p, w_p = _mean_gain(r, PE_PAIRS, paper=True), _mean_gain(r, WEIGHT_PAIRS, paper=True)
    if pe is not None and w is not None:
        text += (f". PE {'raises' if pe > 0 else 'lowers'} Full PSNR by {abs(pe):.2f} dB on average (paper: "
                 f"+{pe_p:.2f} dB) and the weighted map {'raises' if w > 0 else 'lowers'} it by {abs(w):.2f} dB "
                 f"(paper: +{w_p:.2f} dB)")
    scores = {t: _psnr(r, t) for t in PAPER_TABLE_I if _psnr(r, t) is not None}
    if scores:
        best = max(scores, key=scores.get)
        text += (f"; the best variant here is {VARIANT_LABELS[best]}"
                 + (", as in the paper." if best == "true_true" else f" (paper: {VARIANT_LABELS['true_true']})."))
    return text


def _loc_paragraph(loc: dict[str, Any]) -> str:
    p = PAPER_TABLE_II
    a, b = loc["rnr_map_pp"], loc["rnr_map_pp_pf"]
    parts = []
    red = _reduction(a["e_dist"], b["e_dist"])
    if red is not None:
        verb = "falls" if red > 0 else "rises"
        parts.append(f"with the particle filter RNR-Map++'s mean distance error {verb} from {a['e_dist']:.3f} m to "
                     f"{b['e_dist']:.3f} m ({-100 * red:+.1f} %; paper: "
                     f"{-100 * _reduction(p['rnr_map_pp']['e_dist'], p['rnr_map_pp_pf']['e_dist']):+.1f} %)")
    if b["rr"] is not None:
        parts.append(f"its RR is {100 * b['rr']:.1f} %, {_pct_cmp(b['rr'], p['rnr_map_pp_pf']['rr'])}")
    base = loc["rnr_map_pf"]["e_dist"]
    if base is not None and b["e_dist"] is not None:
        better = b["e_dist"] < base
        parts.append(f"with the filter, RNR-Map++ is {'more' if better else 'less'} accurate than RNR-Map "
                     f"({b['e_dist']:.3f} vs {base:.3f} m; paper: {p['rnr_map_pp_pf']['e_dist']:.3f} vs "
                     f"{p['rnr_map_pf']['e_dist']:.3f} m)")
    ln = loc["loc_nerf"]
    if ln["rr"] is not None and b["rr"] is not None:
        parts.append(f"Loc-NeRF reaches RR {100 * ln['rr']:.1f} % (paper: {100 * p['loc_nerf']['rr']:.1f} %), "
                     f"{'below' if ln['rr'] < b['rr'] else 'not below'} ours")
    if b["ms"]:
        rate = 1000 / b["ms"]
        parts.append(f"ours takes {b['ms']:.1f} ms per frame ({rate:.1f} Hz; paper: {p['rnr_map_pp_pf']['ms']:.1f} ms, "
                     f"{1000 / p['rnr_map_pp_pf']['ms']:.1f} Hz), "
                     f"{'within' if rate >= REALTIME_HZ else 'short of'} the {REALTIME_HZ:.0f} Hz real-time mark")
    if ln["ms"] and b["ms"]:
        parts.append(f"Loc-NeRF takes {ln['ms']:.0f} ms, {ln['ms'] / b['ms']:.1f}× ours (paper: "
                     f"{p['loc_nerf']['ms'] / p['rnr_map_pp_pf']['ms']:.1f}×)")
    cl = loc.get("rnr_map_pp_pf_cluster")
    if cl and cl["rr"] is not None and b["rr"] is not None:
        parts.append(f"beyond the paper, reading the same filter out as its heaviest cluster (as ROS AMCL does) "
                     f"instead of eq. 9's mean of all particles gives e_dist {cl['e_dist']:.3f} m and RR "
                     f"{100 * cl['rr']:.1f} % (mean: {b['e_dist']:.3f} m, {100 * b['rr']:.1f} %)")
    return ("Localization: " + "; ".join(parts) + ".") if parts else ""


def _share(counts: tuple[int, int]) -> float:
    return counts[0] / counts[1]


def _nav_paragraph(nav: dict[str, Any]) -> str:
    p = PAPER_TABLE_III
    ours, base = nav["rnr_nav"], nav["rnr_map_optim"]
    t, bt = ours["total"], base["total"]
    text = (f"Navigation: RNR-Nav reaches the goal in {t['k']} of {t['n']} episodes ({100 * t['success']:.1f} %, "
            f"{_pct_cmp(t['success'], p['rnr_nav']['total'][0] / p['rnr_nav']['total'][1])}), "
            f"RNR-Map w/ Optim. in {bt['k']} of {bt['n']} ({100 * bt['success']:.1f} %; paper: "
            f"{100 * _share(p['rnr_map_optim']['total']):.1f} %)")
    diff = t["success"] - bt["success"]
    text += (", so ours is ahead by " if diff > 0 else ", so ours is not ahead: " if diff == 0 else
             ", so ours is behind by ") + (f"{100 * abs(diff):.1f} points" if diff != 0 else "a tie")
    lab, cor = ours["laboratory"]["success"], ours["corridor"]["success"]
    text += (f". The corridor is {'harder' if cor < lab else 'not harder'} than the laboratory for RNR-Nav "
             f"({100 * cor:.1f} % vs {100 * lab:.1f} %; paper: {100 * _share(p['rnr_nav']['corridor']):.1f} % vs "
             f"{100 * _share(p['rnr_nav']['laboratory']):.1f} %)")
    if ours["loc_ms"] and base["loc_ms"]:
        ratio = base["loc_ms"] / ours["loc_ms"]
        paper_ratio = p["rnr_map_optim"]["loc_ms"] / p["rnr_nav"]["loc_ms"]
        text += (f". Its localization takes {ours['loc_ms']:.1f} ms per step, "
                 + (f"{ratio:.1f}× faster than" if ratio >= 1 else f"{1 / ratio:.1f}× slower than")
                 + f" optimisation's {base['loc_ms']:.1f} ms (paper: {p['rnr_nav']['loc_ms']:.1f} vs "
                 f"{p['rnr_map_optim']['loc_ms']:.0f} ms, {paper_ratio:.1f}×)")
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
    """Short paragraphs (Markdown) reading the numbers against the paper and its claims."""
    items = targets(metrics, proposed)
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
        paras.append(_recon_paragraph(metrics["recon"], proposed))
    if "localization" in metrics:
        paras.append(_loc_paragraph(metrics["localization"]))
    if "navigation" in metrics:
        paras.append(_nav_paragraph(metrics["navigation"]))
    if "bench" in metrics:
        paras.append(_bench_paragraph(metrics["bench"]))
    return "\n\n".join(p for p in paras if p) + "\n"
