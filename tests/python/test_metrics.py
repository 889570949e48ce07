"""The paper's metrics pinned with hand-computed cases."""
import numpy as np
import pytest

from pathformer.metrics import (aggregate, error_type, is_valid, precision_recall_f1, score_trajectory,
                                stepwise_accuracy, visits_waypoints)

G = [[1, 0, 0], [2, 0, 0], [2, 1, 0], [2, 2, 0]]


def test_stepwise_exact_and_empty():
    assert stepwise_accuracy(G, G) == 1.0
    assert stepwise_accuracy([], G) == 0.0
    assert stepwise_accuracy([], []) == 1.0


def test_stepwise_truncation_and_overextension_both_cost():
    assert stepwise_accuracy(G[:2], G) == pytest.approx(2 / 4)
    longer = G + [[2, 3, 0], [2, 4, 0]]
    assert stepwise_accuracy(longer, G) == pytest.approx(4 / 6)


def test_stepwise_swap():
    swapped = [[1, 0, 0], [1, 1, 0], [2, 1, 0], [2, 2, 0]]  # x,y moves exchanged at t=2
    assert stepwise_accuracy(swapped, G) == pytest.approx(3 / 4)


def test_precision_recall_f1():
    p, r, f = precision_recall_f1(G[:2], G)
    assert (p, r) == (1.0, 0.5) and f == pytest.approx(2 / 3)
    p, r, f = precision_recall_f1(G + [[2, 3, 0], [2, 4, 0]], G)
    assert (p, r) == (pytest.approx(4 / 6), 1.0) and f == pytest.approx(0.8)
    assert precision_recall_f1([], G) == (0.0, 0.0, 0.0)
    # sets: repeats count once
    p, r, f = precision_recall_f1([[1, 0, 0], [2, 0, 0], [1, 0, 0]], G)
    assert p == 1.0 and r == 0.5


def test_validity():
    assert is_valid([0, 0, 0], G)
    assert not is_valid([0, 0, 0], [[2, 0, 0]])            # jump of 2
    assert not is_valid([0, 0, 0], [[1, 1, 0]])            # diagonal
    assert not is_valid([22, 0, 0], [[23, 0, 0]])          # leaves the lattice box
    assert not is_valid([0, 0, 0], [[1, 0, 0], [1, 0, 0]])  # a zero move is not a step
    assert is_valid([0, 0, 0], [])
    # with the scene's free mask: a blocked cell (or one outside Omega) makes the path invalid
    free = np.ones((45, 45, 35), dtype=bool)
    assert is_valid([0, 0, 0], G, free)
    free[2 + 22, 1 + 22, 0] = False                        # G's third cell
    assert not is_valid([0, 0, 0], G, free) and is_valid([0, 0, 0], G[:2], free)


def test_waypoints_in_order():
    assert visits_waypoints(G, [[2, 0, 0], [2, 2, 0]])
    assert not visits_waypoints(G, [[2, 2, 0], [2, 0, 0]])
    assert not visits_waypoints(G[:3], [[2, 2, 0]])


def test_score_and_aggregate_success_collision_length():
    free = np.ones((45, 45, 35), dtype=bool)
    s = score_trajectory([0, 0, 0], [[2, 2, 0]], G, G, free)
    assert s["success"] and s["length_ratio"] == 1.0 and s["error"] == "none"
    free[2 + 22, 1 + 22, 0] = False
    s2 = score_trajectory([0, 0, 0], [[2, 2, 0]], G, G, free)
    assert not s2["valid"] and not s2["collision_free"] and not s2["success"] and s2["length_ratio"] is None
    # free cells all the way, but a jump: collision-free, not valid
    s3 = score_trajectory([0, 0, 0], [[2, 2, 0]], [[2, 0, 0], [2, 1, 0], [2, 2, 0]], G, np.ones((45, 45, 35), bool))
    assert s3["collision_free"] and not s3["valid"] and not s3["success"]
    agg = aggregate([s, s2, s3])
    assert agg["n"] == 3 and agg["success_rate"] == pytest.approx(1 / 3)
    assert agg["valid_rate"] == pytest.approx(1 / 3) and agg["collision_free_rate"] == pytest.approx(2 / 3)
    assert agg["length_ratio"] == 1.0


def test_error_profile():
    start = [0, 0, 0]
    assert error_type(start, G[:2], G, False) == "E1"
    swapped = [[1, 0, 0], [1, 1, 0], [2, 1, 0], [2, 2, 0]]
    assert error_type(start, swapped, G, True) == "E2"
    nudge = [[0, 1, 0], [1, 1, 0], [2, 1, 0], [2, 2, 0]]
    assert error_type(start, nudge, G, True) == "E3"
    assert error_type(start, [[0, 1, 0]], G, False) == "other"
