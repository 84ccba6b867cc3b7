"""The one peak definition: a centred window of time, cut (not padded) at the interval's ends,
components and resultants alike. Expected values are worked out by hand from the samples."""
import doctest

import numpy as np
import pytest

import cell_bag.peaks
from cell_bag.peaks import COLUMNS, extract_peaks, moving_average, responses


def test_docstring_examples():
    assert doctest.testmod(cell_bag.peaks).failed == 0


def test_window_is_time_centred_and_cut_at_the_ends_on_irregular_samples():
    t = np.array([0, 10, 30, 60, 61, 200], dtype=np.int64) * 1_000_000
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    out = moving_average(t, x, 0.1)     # +-50 ms
    assert out == pytest.approx([2.0, 2.5, 3.0, 3.5, 4.0, 6.0])
    two = moving_average(t, np.column_stack([x, -x]), 0.1)
    assert two[:, 0] == pytest.approx(out) and two[:, 1] == pytest.approx(-out)


def test_a_peak_at_the_termination_is_not_inflated_by_padding():
    """A ramp that ends at its peak (a directional test at the loss of support): the last sample
    averages the samples of the last 50 ms, nothing repeated."""
    t = np.arange(101, dtype=np.int64) * 10_000_000            # 100 Hz, 1 s
    w = np.zeros((101, 6))
    w[:, 1] = -np.linspace(0.0, 50.0, 101)                     # Fy down to -50 N
    pk = extract_peaks(t, w)
    assert pk.index["Fy"] == 100 and pk.index["F"] == 100
    assert pk.values["Fy"] == pytest.approx(np.mean(np.linspace(0, 50, 101)[-6:]))   # 47.5 N
    assert pk.values["F"] == pytest.approx(pk.values["Fy"])
    assert pk.values["Mx"] == 0.0 and pk.smoothed.shape == (101, 8)


def test_the_same_physical_signal_gives_the_same_peak_at_any_rate():
    def half_sine(rate_hz):
        t = np.arange(int(2 * rate_hz) + 1) / rate_hz
        w = np.zeros((t.size, 6))
        w[:, 2] = 20.0 * np.sin(np.pi * t / 2.0)
        w[:, 5] = 0.5 * np.sin(np.pi * t / 2.0)
        return extract_peaks(np.round(t * 1e9).astype(np.int64), w).values

    slow, fast = half_sine(50.0), half_sine(1000.0)
    for c in ("Fz", "F", "Mz", "M"):
        assert slow[c] == pytest.approx(fast[c], rel=2e-3), c
    assert fast["Fz"] == pytest.approx(20.0, rel=2e-3)


def test_resultants_are_norms_smoothed_like_the_components():
    c = np.array([[3.0, 4.0, 0.0, 0.0, 0.0, 2.0], [0.0, 0.0, -5.0, 1.0, 2.0, 2.0]])
    r = responses(c)
    assert r[:, 3] == pytest.approx([5.0, 5.0]) and r[:, 7] == pytest.approx([2.0, 3.0])
    assert r[:, 2] == pytest.approx([0.0, -5.0])          # signed before smoothing
    pk = extract_peaks(np.array([0, 1_000_000_000]), c)   # 1 s apart: no averaging
    assert [pk.values[k] for k in COLUMNS] == pytest.approx([3.0, 4.0, 5.0, 5.0, 1.0, 2.0, 2.0, 3.0])


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError):
        extract_peaks(np.array([], dtype=np.int64), np.zeros((0, 6)))
    with pytest.raises(ValueError):
        extract_peaks(np.arange(3), np.zeros((3, 5)))
