"""Prescribed end motions (msvi.models.beam.end_motion), measurement noise and measurement
files (msvi.io.measurements): exact integrals, exact interpolation, noise statistics, a bit-for-
bit round trip, twist tables integrated exactly for a constant twist and at second order for a
smooth one, and the refusals naming the row and the column."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from msvi.io.measurements import (
    MeasurementError,
    is_twist_file,
    read_poses,
    read_twists,
    write_poses,
)
from msvi.lie import se3
from msvi.models.beam.end_motion import PoseTable, TwistTable, WindowedTwist
from msvi.models.beam.reconstruction import Measurements, add_noise
from msvi.models.beam.seed import XI_0

_log = jax.vmap(se3.log)


@pytest.mark.parametrize("window", ["sin2", "sin4", "none"])
def test_the_angle_is_the_integral_of_the_window(window):
    """θ' = w (fourth-order central differences) and θ(0) = 0; the window vanishes at 0, T."""
    motion = WindowedTwist(XI_0, 2.0, window)
    t = np.linspace(0.05, 1.95, 39)
    h = 1e-3
    derivative = (-motion.angle(t + 2 * h) + 8 * motion.angle(t + h) - 8 * motion.angle(t - h)
                  + motion.angle(t - 2 * h)) / (12 * h)
    assert np.abs(derivative - motion.rate(t)).max() < 1e-11
    assert motion.angle(0.0) == 0.0
    if window != "none":
        assert motion.rate(np.array([0.0, 2.0])).max() < 1e-30
        # the mean rate over the whole window: 1/2 for sin², 3/8 for sin⁴
        assert motion.angle(2.0) / 2.0 == pytest.approx({"sin2": 0.5, "sin4": 0.375}[window],
                                                         rel=1e-14)


def test_the_poses_have_the_windowed_body_twist():
    """g^{-1} ġ = w(t) ξ: the relative pose of two times is exactly exp((θ(t+h) - θ(t-h)) ξ),
    so its logarithm over 2h is the window times the twist up to the O(h²) of the central
    difference, |w''| h² / 6 <= (2π/T)² · 2 h² / 6 for sin⁴."""
    motion = WindowedTwist(XI_0, 2.0, "sin4")
    t = np.array([0.3, 0.9, 1.6])
    h = 1e-4
    g = motion.poses(np.concatenate([t - h, t + h]))
    increment = np.asarray(_log(jnp.asarray(np.linalg.inv(g[:3]) @ g[3:])))
    exact = (motion.angle(t + h) - motion.angle(t - h))[:, None] * np.asarray(XI_0)
    assert np.abs(increment - exact).max() < 1e-15
    expected = motion.rate(t)[:, None] * np.asarray(XI_0)
    bound = (2 * np.pi / 2.0) ** 2 * 2 * h**2 / 6 * np.abs(XI_0).max()
    assert np.abs(increment / (2 * h) - expected).max() < bound


def test_a_pose_table_is_exact_for_a_constant_twist():
    """Interpolation along one-parameter subgroups reproduces exp(t ξ) between the samples."""
    exact = WindowedTwist(XI_0, 2.0, "none")
    table = PoseTable(np.linspace(0.0, 2.0, 11), exact.poses(np.linspace(0.0, 2.0, 11)))
    t = np.linspace(0.0, 2.0, 57)
    assert np.abs(table.poses(t) - exact.poses(t)).max() < 1e-13
    assert table.duration == 2.0


def test_a_pose_table_refuses_bad_times():
    g = WindowedTwist(XI_0, 1.0, "none").poses(np.array([0.0, 0.5, 1.0]))
    with pytest.raises(ValueError, match=r"row 2 has t = 0\.5 after 0\.5$"):
        PoseTable(np.array([0.0, 0.5, 0.5]), g)
    table = PoseTable(np.array([0.0, 0.5, 1.0]), g)
    with pytest.raises(ValueError, match="outside the table's interval"):
        table.poses([1.5])
    with pytest.raises(ValueError, match="window must be one of"):
        WindowedTwist(XI_0, 1.0, "cos")
    with pytest.raises(ValueError, match="T must be positive"):
        WindowedTwist(XI_0, -1.0)


def _measurements(n=2000, seed=1):
    motion = WindowedTwist(XI_0, 2.0, "sin2")
    t = np.linspace(0.0, 2.0, n)
    g0 = motion.poses(t)
    offset = np.eye(4)
    offset[2, 3] = 0.02
    return Measurements(t, g0, g0 @ offset)


def test_noise_has_the_standard_deviations_asked_for():
    """Position noise σ on each coordinate, rotation noise σ on each body angle (the mean squared
    angle is 3σ²), strain noise σ on each component of η_0; no noise leaves the data as they
    are. 2000 samples per statistic: the sample deviation is within 10% of σ."""
    data = _measurements()
    ds = 0.02
    same = add_noise(data, ds)
    assert np.array_equal(same.g0, data.g0) and np.array_equal(same.g1, data.g1)
    noisy = add_noise(data, ds, position=1e-6, seed=3)
    dx = (noisy.g0 - data.g0)[:, :3, 3]
    assert np.std(dx) == pytest.approx(1e-6, rel=0.1) and abs(np.mean(dx)) < 1e-7
    assert np.array_equal(noisy.g0[:, :3, :3], data.g0[:, :3, :3])
    noisy = add_noise(data, ds, rotation=1e-4, seed=4)
    rel = np.swapaxes(data.g0[:, :3, :3], 1, 2) @ noisy.g0[:, :3, :3]
    angle = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert np.mean(angle**2) == pytest.approx(3e-8, rel=0.1)
    noisy = add_noise(data, ds, strain=1e-5, seed=5)
    deta = noisy.strain(ds) - data.strain(ds)
    assert np.std(deta, axis=0) == pytest.approx(np.full(6, 1e-5), rel=0.1)
    assert np.array_equal(noisy.g0, data.g0)
    again = add_noise(data, ds, strain=1e-5, seed=5)
    assert np.array_equal(again.g1, noisy.g1)           # a seed is a seed
    with pytest.raises(ValueError, match="position standard deviation must be >= 0"):
        add_noise(data, ds, position=-1.0)


def test_a_pose_file_reads_back_bit_for_bit(tmp_path):
    data = _measurements(n=7)
    g = np.stack([data.g0, data.g1], axis=1)
    path = write_poses(tmp_path / "m.csv", data.times, g)
    t, back = read_poses(path)
    assert np.array_equal(t, data.times) and np.array_equal(back, g)
    assert not list(tmp_path.glob(".*tmp"))


def _bad_file(tmp_path, how):
    data = _measurements(n=6)
    path = write_poses(tmp_path / "m.csv", data.times, np.stack([data.g0, data.g1], axis=1))
    lines = path.read_text().splitlines()
    header, rows = lines[0].split(","), [line.split(",") for line in lines[1:]]
    if how == "missing":
        col = header.index("R1_23")
        header.pop(col)
        for row in rows:
            row.pop(col)
    elif how == "times":
        rows[3][0] = rows[2][0]
    elif how == "nan":
        rows[4][header.index("y1")] = "nan"
    elif how == "word":
        rows[1][header.index("z0")] = "abc"
    elif how == "rotation":
        rows[2][header.index("R0_12")] = "0.5"
    path.write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n")
    return path


@pytest.mark.parametrize("how, message", [
    ("missing", "missing column R1_23"),
    ("times", r"row 4, column t: the times must increase"),
    ("nan", "row 5, column y1: not a finite number"),
    ("word", "row 2, column z0: not a number: 'abc'"),
    ("rotation", r"row 3: R0 is not a rotation .*columns R0_11..R0_33"),
])
def test_bad_measurement_files_name_the_row_and_the_column(tmp_path, how, message):
    with pytest.raises(MeasurementError, match=message):
        read_poses(_bad_file(tmp_path, how))


def _rotating_twist(t):
    """A body twist whose direction turns: ``[ξ(t), ξ'(t)] ≠ 0``."""
    t = np.asarray(t, float)
    return np.stack([np.cos(2 * t), np.sin(2 * t), 0.3 + 0 * t,
                     0.1 + 0 * t, 0.2 * np.sin(t), 1.0 + 0 * t], axis=1)


def test_a_twist_table_is_exact_for_a_constant_twist():
    """Constant samples ξ_k = ξ integrate to start · exp(t ξ), at and between the samples."""
    start = WindowedTwist((0.3, -0.2, 0.1, 0.0, 0.5, 0.0), 1.0, "none").poses(0.7)[0]
    t = np.linspace(0.0, 2.0, 11)
    table = TwistTable(t, np.tile(XI_0, (t.size, 1)), start)
    exact = WindowedTwist(XI_0, 2.0, "none")
    fine = np.linspace(0.0, 2.0, 57)
    assert np.abs(table.poses(fine) - start @ exact.poses(fine)).max() < 1e-13
    assert table.duration == 2.0


@pytest.mark.parametrize("case", ["fixed direction", "turning"])
def test_a_twist_table_converges_at_second_order(case):
    """Samples of a smooth twist integrate to its motion at second order in the sample
    interval h (the Magnus rule of msvi.models.beam.end_motion): against the exact
    exp(θ(t) ξ) for the windowed twist w(t) ξ of fixed direction, and against the same rule
    on 64 times finer samples for a twist whose direction turns. The observed orders of the
    largest pose error at the samples of h, over the samples h, h/2, h/4, lie in [1.9,
    2.1]."""
    T = 2.0
    times = np.linspace(0.0, T, 41)      # samples of every table below
    if case == "fixed direction":
        motion = WindowedTwist(XI_0, T, "sin2")
        reference = motion.poses(times)

        def twist(t):
            return motion.rate(t)[:, None] * np.asarray(XI_0)
    else:
        twist = _rotating_twist
        fine = np.linspace(0.0, T, 40 * 64 + 1)
        reference = TwistTable(fine, twist(fine)).poses(times)
    errors = []
    for K in (41, 81, 161):
        t = np.linspace(0.0, T, K)
        errors.append(np.abs(TwistTable(t, twist(t)).poses(times) - reference).max())
    orders = np.log2(np.asarray(errors[:-1]) / np.asarray(errors[1:]))
    assert errors[0] > 1e-6, errors        # the test measures the rule, not round-off
    assert np.all((orders > 1.9) & (orders < 2.1)), (errors, orders)


def test_a_twist_table_refuses_bad_samples():
    t = np.array([0.0, 0.5, 1.0])
    xi = np.tile(XI_0, (3, 1))
    with pytest.raises(ValueError, match=r"twists must have shape \(3, 6\)"):
        TwistTable(t, xi[:, :5])
    bad = xi.copy()
    bad[1, 4] = np.nan
    with pytest.raises(ValueError, match="twists: row 1 is not finite"):
        TwistTable(t, bad)
    with pytest.raises(ValueError, match=r"row 2 has t = 0\.5 after 0\.5$"):
        TwistTable(np.array([0.0, 0.5, 0.5]), xi)


def _twist_csv(path, t, xi, units=("s", "1/s", "m/s")):
    header = [f"t [{units[0]}]"] + [f"omega{i} [{units[1]}]" for i in (1, 2, 3)] + \
        [f"v{i} [{units[2]}]" for i in (1, 2, 3)]
    rows = [",".join(repr(float(v)) for v in (tk, *x)) for tk, x in zip(t, xi, strict=True)]
    path.write_text("\n".join([",".join(header), *rows]) + "\n")
    return path


def test_a_twist_file_reads_back_exactly_and_bad_ones_are_refused(tmp_path):
    t = np.linspace(0.0, 1.0, 5)
    xi = _rotating_twist(t)
    path = _twist_csv(tmp_path / "twist.csv", t, xi)
    assert is_twist_file(path) and not is_twist_file(tmp_path / "none.csv")
    back_t, back_xi = read_twists(path)
    assert np.array_equal(back_t, t) and np.array_equal(back_xi, xi)
    with pytest.raises(MeasurementError, match=r"column omega1 is in \[deg/s\]; give it in "
                                               r"\[1/s\]"):
        read_twists(_twist_csv(tmp_path / "deg.csv", t, xi, ("s", "deg/s", "m/s")))
    lines = path.read_text().splitlines()
    (tmp_path / "short.csv").write_text("\n".join([lines[0].replace("v3 [m/s]", "w3")]
                                                  + lines[1:]) + "\n")
    with pytest.raises(MeasurementError, match="missing column v3"):
        read_twists(tmp_path / "short.csv")
    lines[3] = lines[3].replace(lines[3].split(",")[0], lines[2].split(",")[0], 1)
    (tmp_path / "times.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(MeasurementError, match="row 3, column t: the times must increase"):
        read_twists(tmp_path / "times.csv")
