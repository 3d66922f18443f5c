"""Quaternion conventions and continuity."""
import numpy as np

from lmm_train import quat


def test_conversions_round_trip():
    rng = np.random.default_rng(1)
    q = quat.abs(quat.normalize(rng.normal(size=(500, 4))))
    np.testing.assert_allclose(quat.abs(quat.from_xform(quat.to_xform(q))), q, atol=1e-12)
    np.testing.assert_allclose(quat.abs(quat.from_xform_xy(quat.to_xform_xy(q))), q, atol=1e-12)
    np.testing.assert_allclose(quat.abs(quat.from_scaled_angle_axis(quat.to_scaled_angle_axis(q))), q, atol=1e-12)
    axes = {a: np.eye(3)[i] for i, a in enumerate("xyz")}
    for order in ("zyx", "zxy", "xyz", "yxz", "xzy", "yzx"):
        # BVH channel order: R = R_first(a) R_second(b) R_third(c).
        e = rng.uniform(-1.4, 1.4, (100, 3))
        r = [quat.from_angle_axis(e[:, i], axes[a]) for i, a in enumerate(order)]
        np.testing.assert_allclose(quat.abs(quat.from_euler(e, order)),
                                   quat.abs(quat.mul(quat.mul(r[0], r[1]), r[2])), atol=1e-12)


def test_hamilton_product_rotates_column_vectors():
    qz = quat.from_angle_axis(np.array(np.pi / 2), np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(quat.mul_vec(qz, np.array([1.0, 0.0, 0.0])), [0.0, 1.0, 0.0], atol=1e-12)
    qx = quat.from_angle_axis(np.array(np.pi / 2), np.array([1.0, 0.0, 0.0]))
    # (qz qx) v = qz (qx v)
    v = np.array([0.3, -0.2, 0.9])
    np.testing.assert_allclose(quat.mul_vec(quat.mul(qz, qx), v), quat.mul_vec(qz, quat.mul_vec(qx, v)), atol=1e-12)


def test_unroll_makes_sequences_continuous():
    rng = np.random.default_rng(2)
    t = np.linspace(0, 6 * np.pi, 400)
    q = quat.from_angle_axis(t, np.array([0.0, 1.0, 0.0]))
    flips = rng.random(400) < 0.5
    q[flips] *= -1.0
    u = quat.unroll(q)
    assert np.all(np.sum(u[1:] * u[:-1], axis=-1) > 0.0)
    np.testing.assert_allclose(quat.abs(u), quat.abs(q))


def test_xform_xy_is_continuous_where_quaternions_flip():
    # The 2-column representation has no antipodes: q and -q give the same 6 numbers.
    rng = np.random.default_rng(3)
    q = quat.normalize(rng.normal(size=(50, 4)))
    np.testing.assert_allclose(quat.to_xform_xy(q), quat.to_xform_xy(-q), atol=1e-12)
