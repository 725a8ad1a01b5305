"""Table III (image-goal navigation): checked metrics, Markdown and LaTeX in the paper's layout.

Per method and environment the successes ``k`` of ``n`` episodes and ``success = k / n``; the
``total`` pools both environments; ``loc_ms`` is the median localization time per step [ms].  The optional
``map_centre`` row scores the same episodes for an agent that ignores the goal image
(:mod:`rnr.navigation.map_centre`); the optional ``goal_check_tuning`` block of ``navigation.json``
(:mod:`rnr.navigation.tuning`) says which episodes the goal check's thresholds were chosen on.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rnr.errors import DataError
from rnr.reporting.inputs import fmt, hz, mapping, number, numeric_extras, section

METHODS = ("rnr_map_optim", "rnr_nav")  # the paper's row order
OPTIONAL_METHODS = ("rnr_nav_check", "map_centre")  # beyond the paper: a row when navigation.json has it
METHOD_LABELS = {"rnr_map_optim": "RNR-Map w/ Optim.", "rnr_nav": "RNR-Nav (ours)",
                 "rnr_nav_check": "RNR-Nav + goal check (beyond the paper)",
                 "map_centre": "Map centre's landmark (no image; trivial baseline)"}
ENVIRONMENTS = ("laboratory", "corridor")
ENV_LABELS = {"laboratory": "Laboratory", "corridor": "Corridor", "total": "Total"}
# Table III of the paper (real Jackal runs): successes k of n per environment, localization ms
PAPER_TABLE_III: dict[str, dict[str, Any]] = {
    "rnr_map_optim": {"laboratory": (4, 20), "corridor": (1, 12), "total": (5, 32), "loc_ms": 248.0},
    "rnr_nav": {"laboratory": (19, 20), "corridor": (8, 12), "total": (27, 32), "loc_ms": 39.4},
}


def _count(entry: dict[str, Any], key: str, path: Path | str, where: str) -> int:
    value = entry.get(key)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise DataError(f"{path}: `{where}.{key}` must be a non-negative integer, got {value!r}")
    return value


def _episodes(entry: dict[str, Any], path: Path | str, where: str) -> dict[str, Any]:
    k, n = _count(entry, "k", path, where), _count(entry, "n", path, where)
    if n == 0 or k > n:
        raise DataError(f"{path}: `{where}` needs 0 <= k <= n and n >= 1, got k={k}, n={n}")
    if "success" in entry:
        given = number(entry, "success", path, where, lo=0.0, hi=1.0)
        if abs(given - k / n) > 1e-6:
            raise DataError(f"{path}: `{where}.success` = {given} disagrees with k / n = {k}/{n}")
    return {"success": k / n, "k": k, "n": n, **numeric_extras(entry, {"k", "n", "success"})}


def navigation_metrics(data: Any, path: Path | str) -> dict[str, Any]:
    """Checked ``{method: {laboratory|corridor|total: {success, k, n}, loc_ms}}`` from ``navigation.json``.

    ``total`` is computed from the environments; when the file gives one it must agree.
    """
    nav = section(data, "navigation", path)
    out: dict[str, Any] = {}
    for method in (*METHODS, *(m for m in OPTIONAL_METHODS if m in nav)):
        entry = mapping(nav, method, path, "navigation")
        row: dict[str, Any] = {}
        for env in ENVIRONMENTS:
            row[env] = _episodes(mapping(entry, env, path, f"navigation.{method}"), path, f"navigation.{method}.{env}")
        k = sum(row[e]["k"] for e in ENVIRONMENTS)
        n = sum(row[e]["n"] for e in ENVIRONMENTS)
        if "total" in entry:
            given = _episodes(mapping(entry, "total", path, f"navigation.{method}"), path, f"navigation.{method}.total")
            if (given["k"], given["n"]) != (k, n):
                raise DataError(f"{path}: `navigation.{method}.total` is {given['k']}/{given['n']} but the "
                                f"environments sum to {k}/{n}")
        row["total"] = {"success": k / n, "k": k, "n": n}
        row["loc_ms"] = number(entry, "loc_ms", path, f"navigation.{method}", nullable=True, lo=0.0)
        row.update(numeric_extras(entry, set(ENVIRONMENTS) | {"total", "loc_ms"}))
        out[method] = row
    out.update(numeric_extras(nav, set(METHODS) | set(OPTIONAL_METHODS)))
    return out


def tuning_metrics(data: Any, path: Path | str) -> dict[str, Any] | None:
    """The checked optional ``goal_check_tuning`` block of ``navigation.json`` (None when absent): ``table`` and
    ``tuned_on`` (each ``{data_seed, episodes: {env: n}}``), ``same_episodes`` and ``record``."""
    if not isinstance(data, dict) or "goal_check_tuning" not in data:
        return None
    block = mapping(data, "goal_check_tuning", path, "navigation.json")
    out: dict[str, Any] = {}
    for part in ("table", "tuned_on"):
        entry = mapping(block, part, path, "goal_check_tuning")
        where = f"goal_check_tuning.{part}"
        episodes = mapping(entry, "episodes", path, where)
        out[part] = {"data_seed": _count(entry, "data_seed", path, where),
                     "episodes": {env: _count(episodes, env, path, f"{where}.episodes") for env in episodes}}
    for key, kind in (("same_episodes", bool), ("record", str)):
        if not isinstance(block.get(key), kind):
            raise DataError(f"{path}: `goal_check_tuning.{key}` must be a {kind.__name__}")
        out[key] = block[key]
    return out


def _episode_set(part: dict[str, Any]) -> str:
    envs = [f"the {ENV_LABELS.get(env, env)}'s {n}" for env, n in part["episodes"].items()]
    return f"{' and '.join(envs)} episodes of `data_seed` {part['data_seed']}"


def tuning_sentence(tuning: dict[str, Any]) -> str:
    """Which episodes Table III reports and which the goal check's thresholds were chosen on, in words."""
    table, tuned = tuning["table"], tuning["tuned_on"]
    total = sum(table["episodes"].values())
    text = (f"Episodes: Table III reports every ordered landmark pair as start and goal, {_episode_set(table)} "
            f"({total} per method). The goal check's thresholds and switches (`navigation.goal_check`) were "
            f"chosen on {_episode_set(tuned)} ({tuning['record']}). ")
    if tuning["same_episodes"]:
        return text + (f"These are the same {total} episodes: RNR-Nav + goal check is scored on the episodes it "
                       "was tuned on, not on held-out ones, so its success rate is optimistic. The paper's rows "
                       "have no goal check.\n")
    return text + "Table III's episodes are other ones, held out from that tuning.\n"


def _rate(k: int, n: int) -> str:
    return f"{100.0 * k / n:.1f} ({k}/{n})"


def navigation_markdown(nav: dict[str, Any], tuning: dict[str, Any] | None = None) -> str:
    """Table III in Markdown: success % (k/n) and localization time, ours beside the paper's; with ``tuning``
    (:func:`tuning_metrics`), which episodes it reports and which the goal check was tuned on."""
    rows = ["| Method | Environment | Success (%) ↑ | paper | Loc. time (ms) ↓ | paper |", "|:--|:--|--:|--:|--:|--:|"]
    for method in _rows(nav):
        r, p = nav[method], PAPER_TABLE_III.get(method)
        for i, env in enumerate((*ENVIRONMENTS, "total")):
            label = METHOD_LABELS[method] if i == 0 else ""
            time, paper_time = "", ""
            if i == 0:
                rate = hz(r["loc_ms"])
                time = "–" if method == "map_centre" else f"{fmt(r['loc_ms'], 1)} ({fmt(rate, 2)} Hz)"
                paper_time = "–" if p is None else f"{p['loc_ms']:.1f} ({hz(p['loc_ms']):.2f} Hz)"
            ours = _rate(r[env]["k"], r[env]["n"])
            if env == "total":
                ours, env_label = f"**{ours}**", "**Total**"
            else:
                env_label = ENV_LABELS[env]
            rows.append(f"| {label} | {env_label} | {ours} | {'–' if p is None else _rate(*p[env])} | {time} "
                        f"| {paper_time} |")
    text = ("\n".join(rows) + "\n\nOurs: simulated Laboratory and Corridor environments; the paper's: a real Jackal "
            "UGV with a Kinect v1.\n")
    if "rnr_nav_check" in nav:
        text += ("\nRNR-Nav + goal check (beyond the paper, rnr/navigation/goal_check.py and keyframes.py): the goal "
                 "pose is the correlation heatmap mode (of the first `navigation.goal_check.goal_candidates`, each "
                 "cell also at the yaw its depth fits best with `navigation.goal_check.goal_yaw_sweep`, and, with "
                 "`navigation.goal_check.goal_search`, the best poses of a search of the goal depth over the whole "
                 "occupancy map; refined) that the goal image's depth fits best on the occupancy map and, with "
                 "`navigation.goal_check.goal_photo`, that the mapping drive's keyframes confirm best (same depth, "
                 "same colour), instead of the heatmap's peak; a goal the keyframes do not confirm, or that two "
                 "places explain alike, is refused; with `navigation.goal_check.track_scan` the particle filter also "
                 "weighs each frame's depth on the occupancy map's likelihood field. With "
                 "`navigation.goal_check.start_check` the first frame is located the same way (again every "
                 "`navigation.goal_check.start_check_every` steps of the first look-around until found) and the "
                 "filter starts there, without particle injection afterwards unless "
                 "`navigation.goal_check.track_recovery`.\n")
    if "map_centre" in nav:
        text += ("\nMap centre's landmark (no image; trivial baseline, rnr/navigation/map_centre.py): an agent that "
                 "ignores the goal image, drives to the landmark nearest the centre of the map's observed cells "
                 "and stops exactly on it, scored on the same episodes (success: that landmark within "
                 "`navigation.sim.success_m` of the goal landmark; no drive is simulated, so no collision, step "
                 "limit or localization error: the most such an agent gets).\n")
    if tuning is not None:
        text += "\n" + tuning_sentence(tuning)
    timed = [m for m in _rows(nav) if isinstance(nav[m].get("goal_ms"), float)]
    if timed:
        text += ("\nLocating the goal image (once per episode, median): "
                 + ", ".join(f"{METHOD_LABELS[m]} {nav[m]['goal_ms'] / 1000.0:.2f} s" for m in timed) + ".\n")
    return text


def _rows(nav: dict[str, Any]) -> list[str]:
    return [m for m in (*METHODS, *OPTIONAL_METHODS) if m in nav]


def navigation_latex(nav: dict[str, Any]) -> str:
    """Table III as a booktabs tabular in the paper's layout (needs multirow)."""
    lines = [r"\begin{tabular}{@{}c c | c c@{}}", r"\toprule",
             r"\textbf{Method} & \textbf{Environment} & {\textbf{Success Rate} (\%) $\uparrow$} & "
             r"\textbf{Loc. Time($\boldsymbol{ms}$)} $\downarrow$ \\ \midrule"]
    labels = {"rnr_map_optim": r"\begin{tabular}[c]{@{}c@{}}RNR-Map\\ w/ Optim.\end{tabular}",
              "rnr_nav": r"\textbf{RNR-Nav (Ours)}",
              "rnr_nav_check": r"\begin{tabular}[c]{@{}c@{}}RNR-Nav\\ + goal check\end{tabular}",
              "map_centre": r"\begin{tabular}[c]{@{}c@{}}Map centre\\ (no image)\end{tabular}"}
    rows = _rows(nav)
    for j, method in enumerate(rows):
        r = nav[method]
        rate = hz(r["loc_ms"])
        time = "--" if r["loc_ms"] is None else (rf"\multirow{{3}}{{*}}{{\begin{{tabular}}[c]{{@{{}}c@{{}}}}"
                                                rf"{fmt(r['loc_ms'], 1)} \\ ({fmt(rate, 2)}Hz)\end{{tabular}}}}")
        for i, env in enumerate((*ENVIRONMENTS, "total")):
            first = rf"\multirow{{3}}{{*}}{{{labels[method]}}}" if i == 0 else ""
            cell = _rate(r[env]["k"], r[env]["n"])
            end = r" \\" + (r" \midrule" if env == "total" and j < len(rows) - 1 else "")
            lines.append(f"{first} & {ENV_LABELS[env]} & {{{cell}}} & {time if i == 0 else ''}{end}")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"
