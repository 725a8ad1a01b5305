"""Table III's rows from the episodes' outcomes, and the stage's summary line."""

import numpy as np

from rnr.navigation.map_centre import MAP_CENTRE
from rnr.navigation.navigation_suite import success_counts, table3_summary


def test_a_table_row_counts_successes_per_environment_and_in_total():
    row = success_counts([("laboratory", True), ("laboratory", False), ("corridor", True), ("corridor", True),
                          ("laboratory", True)])
    assert row["laboratory"] == {"k": 2, "n": 3, "success": 2 / 3}
    assert row["corridor"] == {"k": 2, "n": 2, "success": 1.0}
    assert row["total"] == {"k": 4, "n": 5, "success": 0.8}
    empty = success_counts([("laboratory", False)])
    assert empty["corridor"]["n"] == 0 and np.isnan(empty["corridor"]["success"])
    table = {MAP_CENTRE: row | {"loc_ms": None, "goal_ms": None}}
    assert table3_summary(table) == ("Map centre's landmark (no image): 4/5 (lab 2/3, corridor 2/2), loc n/a ms, "
                                     "goal located in n/a ms")
