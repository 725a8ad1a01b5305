"""Table III's trivial-baseline row and the sentence saying which episodes the goal check was tuned on."""

import copy

import pytest

from rnr.errors import DataError
from rnr.reporting.navigation_table import navigation_latex, navigation_markdown, navigation_metrics, tuning_metrics

NAV = {"navigation": {
    "rnr_nav": {"laboratory": {"k": 17, "n": 20}, "corridor": {"k": 7, "n": 12}, "loc_ms": 41.2},
    "rnr_map_optim": {"laboratory": {"k": 6, "n": 20}, "corridor": {"k": 2, "n": 12}, "loc_ms": 262.5},
    "map_centre": {"laboratory": {"k": 4, "n": 20, "success": 0.2}, "corridor": {"k": 3, "n": 12},
                   "total": {"k": 7, "n": 32}, "loc_ms": None, "goal_ms": None}},
    "goal_check_tuning": {"table": {"data_seed": 0, "episodes": {"laboratory": 20, "corridor": 12}},
                          "tuned_on": {"data_seed": 0, "episodes": {"laboratory": 20, "corridor": 12}},
                          "same_episodes": True, "record": "docs/studies/goal-check-search.md"}}


def test_the_map_centre_row_has_its_successes_and_no_time():
    nav = navigation_metrics(NAV, "nav.json")
    assert nav["map_centre"]["total"] == {"success": 7 / 32, "k": 7, "n": 32} and nav["map_centre"]["loc_ms"] is None
    md = navigation_markdown(nav)
    assert "| Map centre's landmark (no image; trivial baseline) | Laboratory | 20.0 (4/20) | – | – | – |" in md
    assert "|  | **Total** | **21.9 (7/32)** | – |  |  |" in md
    assert "an agent that ignores the goal image, drives to the landmark nearest the centre" in md
    tex = navigation_latex(nav)
    assert r"\multirow{3}{*}{\begin{tabular}[c]{@{}c@{}}Map centre\\ (no image)\end{tabular}} & Laboratory & " \
           r"{20.0 (4/20)} & -- \\" in tex


def test_the_report_says_plainly_when_table_iii_scores_the_goal_check_on_its_tuning_episodes():
    tuning = tuning_metrics(NAV, "nav.json")
    md = navigation_markdown(navigation_metrics(NAV, "nav.json"), tuning)
    assert ("Episodes: Table III reports every ordered landmark pair as start and goal, the Laboratory's 20 and the "
            "Corridor's 12 episodes of `data_seed` 0 (32 per method). The goal check's thresholds and switches "
            "(`navigation.goal_check`) were chosen on the Laboratory's 20 and the Corridor's 12 episodes of "
            "`data_seed` 0 (docs/studies/goal-check-search.md). These are the same 32 episodes: RNR-Nav + goal check "
            "is scored on the episodes it was tuned on, not on held-out ones, so its success rate is optimistic.") in md
    other = copy.deepcopy(NAV)
    other["goal_check_tuning"].update(same_episodes=False, table={"data_seed": 3, "episodes": {"laboratory": 20,
                                                                                             "corridor": 12}})
    md = navigation_markdown(navigation_metrics(other, "nav.json"), tuning_metrics(other, "nav.json"))
    assert "episodes of `data_seed` 3 (32 per method)" in md and "other ones, held out from that tuning" in md
    assert "optimistic" not in md
    assert tuning_metrics(NAV["navigation"], "nav.json") is None  # no block, no sentence


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.pop("same_episodes"), "goal_check_tuning.same_episodes"),
    (lambda t: t.update(record=3), "goal_check_tuning.record"),
    (lambda t: t["table"].pop("episodes"), "goal_check_tuning.table.episodes"),
    (lambda t: t["tuned_on"]["episodes"].update(corridor=-1), "goal_check_tuning.tuned_on.episodes.corridor"),
])
def test_a_bad_tuning_block_names_its_key(edit, message):
    data = copy.deepcopy(NAV)
    edit(data["goal_check_tuning"])
    with pytest.raises(DataError, match=message):
        tuning_metrics(data, "nav.json")
