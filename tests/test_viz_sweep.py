"""The sweep figure's jitter: drawn from the Generator it is given, nothing else."""

import numpy as np
import pytest

from slamnav.viz.sweep import metrics_vs_param_figure

DATA = {"error_m": {"a": [0.1, 0.2, 0.2, 0.3], "b": [0.5, 0.5, 0.6, None]},
        "reached": {"a": [True, False, True, True], "b": [True, True, True, True]}}


def _dots(fig):
    ax = fig.axes[0]
    return [line.get_xdata() for line in ax.lines if line.get_marker() == "."]


def test_jitter_is_the_generators_draws():
    fig = metrics_vs_param_figure("p", ["a", "b"], DATA, rng=np.random.default_rng(7))
    ref = np.random.default_rng(7)
    expected = [0 + ref.uniform(-0.12, 0.12, 4), 1 + ref.uniform(-0.12, 0.12, 3)]
    got = _dots(fig)
    assert len(got) == 2
    for g, e in zip(got, expected):
        np.testing.assert_array_equal(g, e)
    # another seed, other offsets; a rate panel draws no dots (no jitter)
    other = _dots(metrics_vs_param_figure("p", ["a", "b"], DATA, rng=np.random.default_rng(8)))
    assert not np.array_equal(other[0], got[0])
    assert _dots(metrics_vs_param_figure("p", ["a", "b"], {"reached": DATA["reached"]},
                                         rng=np.random.default_rng(7))) == []


def test_the_generator_is_required():
    with pytest.raises(TypeError):
        metrics_vs_param_figure("p", ["a", "b"], DATA)
