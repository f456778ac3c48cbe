"""The known-ids outlier gate (``outlier_gate_prob``): a sighting whose id names the
wrong landmark (a misread barcode) is not fused, a right one is, at the rate χ²(2)
gives; every update form and both kernel backends agree; unknown association ignores
it; the CLI refuses a bad value."""

import math

import numpy as np
import pytest
from scipy import stats

from kernel_refs import NB
from slam_refs import observe, slam_with_config
from slamnav.config.slam import SlamSettings, chi2_2_quantile
from slamnav.geometry import wrap_angle
from slamnav.slam import EkfSlam
from slamnav.types import Obs, Odom

#: eight landmarks on a ring of radius 4 m about the drive's circle
L = np.array([[4 * math.cos(a), 4 * math.sin(a)] for a in np.linspace(0, 2 * math.pi, 9)[:-1]])
Q = np.diag([0.02 ** 2, 0.02 ** 2, 0.01 ** 2])
SIG = (0.1, 0.02)


def _drive(seed, steps=120, misread_at=None):
    """Known-ids scans along a circle of radius 1.5 m: (odom, z, ids) per step, and
    the true poses. At ``misread_at`` the sighting of the first visible landmark is
    labelled with the id of one on the far side of the ring."""
    rng = np.random.default_rng(seed)
    x = np.array([1.5, 0.0, math.pi / 2])
    u = np.array([0.15, 0.0, 0.1])
    out, truth = [], []
    for k in range(steps):
        c, s = math.cos(x[2]), math.sin(x[2])
        x = np.array([x[0] + c * u[0], x[1] + s * u[0], wrap_angle(x[2] + u[2])])
        du = u + rng.multivariate_normal(np.zeros(3), Q)
        d = L - x[:2]
        vis = np.flatnonzero(np.abs(wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - x[2])) < 1.2)
        z = observe(rng, L, x, vis, SIG)
        ids = vis.tolist()
        if k == misread_at and len(ids):
            ids[0] = int((ids[0] + 4) % len(L))
            if ids[0] in ids[1:]:
                ids[0] = int((ids[0] + 1) % len(L))
        out.append((Odom(k + 1.0, du, Q), z, ids))
        truth.append(x)
    return out, np.array(truth)


def _filter(**kw):
    s = dict(association="known", sigma_range_m=SIG[0], sigma_bearing_rad=SIG[1],
             initial_pose=(1.5, 0.0, math.pi / 2), kernels="numpy")
    s.update(kw)
    return EkfSlam(SlamSettings(**s))


def _run(e, steps, drop=None):
    """Drive ``e``; ``drop`` = (step, obs row) left out of that scan. Decisions of
    every step, kept."""
    decs = []
    for k, (odom, z, ids) in enumerate(steps):
        e.predict(odom)
        if drop is not None and k == drop[0]:
            z, ids = np.delete(z, drop[1], axis=0), ids[:drop[1]] + ids[drop[1] + 1:]
        decs.append(e.update(odom.t, z, ids))
    return decs


def test_a_misread_id_is_rejected_exactly_as_if_it_had_not_been_seen():
    steps, _ = _drive(1, misread_at=60)
    gated = _filter(outlier_gate_prob=0.999999)
    decs = _run(gated, steps)
    assert decs[60][0].kind == "outlier" and decs[60][0].d2 > 100
    assert gated.counts["outlier"] == 1
    assert all(d.kind in ("matched", "new") for k, ds in enumerate(decs) for d in ds if k > 0
               and (k, d.index) != (60, 0))
    # the same run with that sighting never given: the same numbers to the bit
    ref = _filter(outlier_gate_prob=0.999999)
    _run(ref, steps, drop=(60, 0))
    assert np.array_equal(gated.state, ref.state)
    assert np.array_equal(gated.cov, ref.cov)


def test_without_the_gate_the_misread_is_fused_and_bends_the_estimate():
    steps, truth = _drive(1, misread_at=60)
    plain, gated = _filter(outlier_gate_prob=1.0), _filter(outlier_gate_prob=0.999999)
    errs = {}
    for name, e in (("plain", plain), ("gated", gated)):
        decs = _run(e, steps[:61])
        errs[name] = float(np.hypot(*(e.pose[:2] - truth[60, :2])))
        if name == "plain":
            assert decs[60][0].kind == "matched" and plain.counts["outlier"] == 0
    assert errs["plain"] > 3 * errs["gated"] and errs["plain"] > 0.1, errs


def test_right_ids_are_rejected_at_the_chi2_rate():
    """40 drives, ~12,000 right sightings, gate at 0.99 (d² 9.21): the rejected share
    lies in the binomial 99.9 % band about 1 %: the gate's d² is the innovation's
    own (S with R, the pose and the landmark), not a distance."""
    n = rej = 0
    for seed in range(40):
        steps, _ = _drive(100 + seed)
        e = _filter(outlier_gate_prob=0.99)
        for ds in _run(e, steps)[1:]:
            n += len(ds)
            rej += sum(d.kind == "outlier" for d in ds)
    lo, hi = stats.binom.ppf([0.0005, 0.9995], n, 0.01)
    assert n > 10000 and lo <= rej <= hi, (n, rej, lo, hi)


def test_the_gate_is_the_chi2_quantile():
    assert SlamSettings().outlier_gate_prob == 1 and SlamSettings().outlier_gate_d2 == math.inf
    s = SlamSettings(outlier_gate_prob=0.999999)
    assert s.outlier_gate_d2 == pytest.approx(chi2_2_quantile(0.999999))
    assert s.outlier_gate_d2 == pytest.approx(-2 * math.log(1e-6), rel=1e-6)


FORMS = [{}, {"update": "sequential"}, {"joseph": True}, {"fej": True}, {"invariant": True},
         {"range_bias_std_m": 0.2}, {"turn_scale_std": 0.1}]
if NB is not None:
    FORMS += [{"kernels": "numba"}, {"kernels": "numba", "invariant": True}]


@pytest.mark.parametrize("form", FORMS, ids=lambda f: ",".join(f"{k}={v}" for k, v in f.items())
                         or "batch")
def test_every_update_form_rejects_the_misread_and_only_it(form):
    steps, truth = _drive(2, misread_at=40)
    e = _filter(outlier_gate_prob=0.999999, **form)
    decs = _run(e, steps)
    out = [(k, d.index) for k, ds in enumerate(decs) for d in ds if d.kind == "outlier"]
    assert out == [(40, 0)]
    assert np.hypot(*(e.pose[:2] - truth[-1, :2])) < 0.3


def test_unknown_association_ignores_the_gate():
    steps, _ = _drive(3)
    a = _filter(association="nn")
    b = _filter(association="nn", outlier_gate_prob=0.9)
    for e in (a, b):
        for odom, z, _ in steps:
            e.predict(odom)
            e.update(odom.t, z)
    assert np.array_equal(a.state, b.state) and b.counts["outlier"] == 0


@pytest.mark.parametrize("bad", ["1.5", "0", "-0.5", "nan", "inf"])
def test_the_cli_refuses_a_bad_gate(tmp_path, capsys, bad):
    recs = [Odom(1.0, np.array([0.1, 0.0, 0.0]), Q), Obs(1.0, 2.0, 0.1, 0)]
    rc, err, summ = slam_with_config(tmp_path, recs, f"[slam]\noutlier_gate_prob = {bad}\n",
                                     capsys)
    assert rc == 2 and summ is None
    assert len(err) == 1 and "outlier_gate_prob" in err[0] and "Traceback" not in err[0]


def test_the_cli_counts_the_rejected_in_the_summary(tmp_path):
    steps, _ = _drive(1, misread_at=60)
    recs = []
    for odom, z, ids in steps:
        recs.append(odom)
        recs += [Obs(odom.t, float(r), float(b), int(i)) for (r, b), i in zip(z, ids)]
    cfg = ("[slam]\noutlier_gate_prob = 0.999999\nsigma_range_m = 0.1\n"
           "sigma_bearing_rad = 0.02\ninitial_pose = [1.5, 0.0, 1.5707963267948966]\n")
    rc, _, summ = slam_with_config(tmp_path, recs, cfg)
    assert rc == 0
    assert summ["counts"]["outlier"] == 1, summ["counts"]
