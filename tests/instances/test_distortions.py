import numpy as np
import pytest

from olistvrp.instances.distortions import distort


def _grid(k=41):
    g = np.linspace(0, 1, k)
    return np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)


@pytest.mark.parametrize("kind", ["barrel", "pincushion"])
def test_identity_at_zero_and_points_stay_in_square(kind):
    xy = _grid()
    np.testing.assert_allclose(distort(xy, kind, 0.0), xy, atol=1e-15)
    for alpha in (0.1, 0.3, 0.5):
        out = distort(xy, kind, alpha)
        assert out.min() >= 0 and out.max() <= 1
        np.testing.assert_allclose(distort(np.array([[0.5, 0.5]]), kind, alpha), [[0.5, 0.5]])


def test_formulas_and_directions():
    a = 0.4
    # Pincushion fixes the corners and pulls the edge midpoints inward.
    np.testing.assert_allclose(
        distort(np.array([[1.0, 1.0], [1.0, 0.5]]), "pincushion", a),
        [[1.0, 1.0], [0.5 + 0.5 * (1 + a) / (1 + 2 * a), 0.5]],
    )
    # Barrel fixes the edge midpoints and pulls the corners inward.
    np.testing.assert_allclose(
        distort(np.array([[1.0, 0.5], [1.0, 1.0]]), "barrel", a), [[1.0, 0.5], [0.5 + 0.5 * (1 + a) / (1 + 2 * a)] * 2]
    )


def test_radial_order_is_kept_so_no_points_fold():
    r = np.linspace(0, 1, 200)
    ray = np.stack([0.5 + 0.5 * r, 0.5 + 0.5 * r], -1)  # centre to corner, the longest ray
    for kind in ("barrel", "pincushion"):
        out = distort(ray, kind, 0.5)
        assert np.all(np.diff(out[:, 0]) > 0)


def test_uniform_points_change_density_as_described():
    rng = np.random.default_rng(0)
    xy = rng.random((20000, 2))
    radius = lambda p: np.hypot(*(2 * p - 1).T)  # noqa: E731
    inner = lambda p: float((radius(p) < 0.5).mean())  # noqa: E731
    assert inner(distort(xy, "pincushion", 0.5)) > inner(xy) + 0.05  # denser centre
    assert inner(distort(xy, "barrel", 0.5)) < inner(xy) - 0.05  # mass pushed to a ring


def test_bad_arguments():
    with pytest.raises(ValueError, match="unknown distortion"):
        distort(_grid(3), "fisheye", 0.1)
    with pytest.raises(ValueError, match=">= 0"):
        distort(_grid(3), "barrel", -0.1)
    with pytest.raises(ValueError, match="<= 0.5"):
        distort(_grid(3), "barrel", 0.8)
    with pytest.raises(ValueError, match="unit square"):
        distort(np.array([[2.0, 0.0]]), "pincushion", 0.1)
