"""Straight-line matrices."""

from __future__ import annotations

import math

import numpy as np
import pytest

from olistvrp.roads.flying import EARTH_RADIUS_M, euclidean_m, flying_matrix, haversine_m


def test_one_degree_of_latitude() -> None:
    d = haversine_m(np.array([0.0, 1.0]), np.array([0.0, 0.0]))
    assert d[0, 1] == pytest.approx(math.pi * EARTH_RADIUS_M / 180, rel=1e-12)
    assert d[0, 1] == pytest.approx(111_195, abs=1)


def test_sao_paulo_to_rio() -> None:
    # Centres from anchors.md; great-circle distance ~ 360.7 km (R = 6371.0088 km).
    d = haversine_m(np.array([-23.533773, -22.908333]), np.array([-46.625290, -43.196388]))
    assert 355_000 < d[0, 1] < 365_000
    assert d[0, 1] == d[1, 0] and d[0, 0] == 0


def test_euclidean_and_int32_rounding() -> None:
    m = flying_matrix("euclidean", np.zeros(3), np.zeros(3), np.array([0.0, 3.0, 0.5]), np.array([0.0, 4.0, 0.0]))
    assert m.dtype == np.int32
    assert m.tolist() == [[0, 5, 1], [5, 0, 5], [1, 5, 0]]  # 0.5 -> 1 (half up), |(3,4)-(0.5,0)| = 4.72 -> 5
    np.testing.assert_allclose(euclidean_m(np.array([0.0, 3.0]), np.array([0.0, 4.0]))[0, 1], 5.0)


def test_unknown_metric() -> None:
    with pytest.raises(ValueError, match="flying metric must be one of"):
        flying_matrix("manhattan", np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
