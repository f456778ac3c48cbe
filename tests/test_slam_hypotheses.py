"""The bank of EKF hypotheses (slamnav.slam.hypotheses): off by default, recovers from a
wrong match, deterministic, never more than K."""

import math

import numpy as np
import pytest

from slamnav.config.scenario import load_scenario
from slamnav.config.slam import SlamSettings
from slamnav.models import range_bearing as rb
from slamnav.slam import EkfSlam, run_slam
from slamnav.slam.hypotheses import HypothesisBank
from slamnav.slam.run import drive, iter_steps, start_stamp
from slamnav.types import Obs, Odom

# L1 and L2 1 m apart, L3 far to the side
LMS = np.array([[5.0, 0.5], [5.0, -0.5], [0.0, 5.0]])


def _obs(t, pose, which):
    z = rb.h_batch(np.asarray(pose, float), LMS[which])
    return [Obs(t, float(r), float(b)) for r, b in z]


def _ambiguous_log():
    """The map is built at the origin; then the robot slides 1 m to −y while its
    odometry says it stood still (σ 1 m), and sees L2 only — where L1 is predicted. NN
    takes L1; a later sighting of L3 (and L1) tells which was right."""
    tiny = np.diag([1e-8, 1e-8, 1e-10])
    recs = [Odom(1.0, np.zeros(3), tiny), *_obs(1.0, (0, 0, 0), [0, 1, 2]),
            Odom(2.0, np.zeros(3), np.diag([1.0, 1.0, 1e-8])),
            *_obs(2.0, (0, -1, 0), [1])]
    for t in (3.0, 4.0, 5.0):
        recs += [Odom(t, np.zeros(3), tiny), *_obs(t, (0, -1, 0), [2, 0])]
    return recs


def _settings(**kw):
    return SlamSettings(association="nn", sigma_range_m=0.05, sigma_bearing_rad=0.01, **kw)


def test_single_filter_takes_the_wrong_landmark_and_the_bank_recovers():
    recs = _ambiguous_log()
    one = run_slam(recs, _settings())
    bank = run_slam(recs, _settings(hypotheses=4))
    # the single filter stayed at the origin (wrong match) and doubled landmarks
    assert abs(one.poses[-1, 1]) < 0.3
    assert one.map_ids.size > 3
    # the bank's best hypothesis took L2 at t = 2 and is where the robot is
    assert bank.poses[-1, 1] == pytest.approx(-1.0, abs=0.1)
    assert bank.map_ids.size == 3
    np.testing.assert_allclose(np.sort(bank.map_means, axis=0), np.sort(LMS, axis=0),
                               atol=0.1)
    # its whole history: the row at t = 2 is already the corrected pose
    i2 = int(np.flatnonzero(bank.times == 2.0)[0])
    assert bank.poses[i2, 1] == pytest.approx(-1.0, abs=0.1)
    h = bank.summary["hypotheses"]
    assert h["kept"] >= 1 and h["best_changes"] >= 1
    # map snapshots are the best hypothesis' too: at t = 2 it already has 3 landmarks
    snap = run_slam(recs, _settings(hypotheses=4), snapshot_every=1).snapshots
    assert [sn[0] for sn in snap] == [1.0, 2.0, 3.0, 4.0, 5.0, 5.0]
    assert all(sn[1].size == 3 for sn in snap)
    one_snap = run_slam(recs, _settings(), snapshot_every=1).snapshots
    assert one_snap[-1][1].size > 3


def _sim_records(seed=0):
    from slamnav.simulation import simulate
    sc = load_scenario("thesis-20", {"duration_s": 40.0})
    return simulate(sc, seed=seed).log_records()


def test_one_hypothesis_is_the_single_filter():
    recs = list(_sim_records(1))
    s = _settings()
    assert s.hypotheses == 1
    ref = EkfSlam(s)
    n_odom = sum(isinstance(r, Odom) for r in recs)
    t, p, c, _ = drive(ref, iter_steps(recs), n_odom + 1, start_stamp(recs))
    run = run_slam(recs, s)
    assert run.poses.tobytes() == p.tobytes() and run.times.tobytes() == t.tobytes()
    assert run.pose_covs.tobytes() == c.tobytes()
    ids, means, _ = ref.landmarks()
    assert run.map_means.tobytes() == means.tobytes()
    assert np.asarray(ref.nis).tobytes() == run.nis.tobytes()
    assert "hypotheses" not in run.summary


def test_forced_assignment_equal_to_its_own_is_the_same_update_and_copy_is_independent():
    recs = _ambiguous_log()
    s = _settings()
    e = EkfSlam(s)
    e.predict(recs[0])
    e.update(1.0, np.array([[o.range, o.bearing] for o in recs[1:4]]))
    e.predict(recs[4])
    z = np.array([[o.range, o.bearing] for o in recs[5:6]])
    f = e.copy()
    d = e.update(2.0, z)
    f2 = f.copy()
    slot = f._slot_of[d[0].landmark_id]
    f.update(2.0, z, assign=[slot])
    assert e.state.tobytes() == f.state.tobytes() and e.cov.tobytes() == f.cov.tobytes()
    # f2 was copied before f's update: untouched by it
    assert f2.counts["scans"] == 1 and f2.cov[0, 0] > 10 * f.cov[0, 0]
    f2.update(2.0, z, assign=[-1])
    assert f2.n_landmarks == 4 and f.n_landmarks == 3


def test_bank_is_deterministic_and_keeps_at_most_k():
    recs = list(_sim_records(2))
    # a loose margin and odometry noise the filter underrates: many branches
    s = SlamSettings(association="nn", hypotheses=3, hypothesis_margin_d2=9.0)
    a = run_slam(recs, s)
    b = run_slam(recs, s)
    assert a.poses.tobytes() == b.poses.tobytes()
    assert a.map_means.tobytes() == b.map_means.tobytes()
    assert a.summary["hypotheses"] == b.summary["hypotheses"]

    e = EkfSlam(s)
    bank = HypothesisBank(e)
    sizes = []
    for st in iter_steps(recs):
        name = type(st).__name__
        if name == "PredictStep":
            bank.predict(st.odom)
        elif name == "ScanStep":
            bank.update(st.t, st.z)
            sizes.append(len(bank.hyps))
            scores = [h.score for h in bank.hyps]
            assert scores == sorted(scores, reverse=True)
    assert max(sizes) == 3 and all(1 <= n <= 3 for n in sizes)
    assert bank.stats["alternatives"] > bank.stats["kept"] > 0
    # the hypotheses are distinct filters
    assert len({id(h.ekf) for h in bank.hyps}) == len(bank.hyps)
    assert math.isfinite(bank.hyps[0].score)


def _two_scan_filter(**kw):
    recs = _ambiguous_log()
    e = EkfSlam(_settings(**kw))
    e.predict(recs[0])
    e.update(1.0, np.array([[o.range, o.bearing] for o in recs[1:4]]))
    e.predict(recs[4])
    return e


def test_near_copies_are_merged_and_real_alternatives_kept():
    from slamnav.slam.hypotheses import _Hyp, _Segment, _same_estimate
    e = _two_scan_filter(hypotheses=4)
    assert _same_estimate(e, e.copy(), 1.0)
    # a landmark moved by 2σ (d² 4): a different estimate; by 0.5σ: the same at d² ≤ 1
    _, _, covs = e.landmarks()
    for k, same in ((2.0, False), (0.5, True)):
        f = e.copy()
        f._x[3] += k * math.sqrt(covs[0, 0, 0])
        assert _same_estimate(e, f, 1.0) is same
    # the pose moved by 2σ in heading; one landmark more
    f = e.copy()
    f._x[2] += 2.0 * math.sqrt(e.pose_cov[2, 2])
    assert not _same_estimate(e, f, 1.0)
    g = e.copy()
    g.update(2.0, np.array([[3.0, 0.2]]), assign=[-1])
    assert not _same_estimate(e, g, 1.0) and not _same_estimate(g, e, 1.0)

    bank = HypothesisBank(e)
    bank.hyps += [_Hyp(e.copy(), -1.0, _Segment(None)), _Hyp(f, -2.0, _Segment(None)),
                  _Hyp(e.copy(), -3.0, _Segment(None))]
    bank._merge()
    assert [h.score for h in bank.hyps] == [0.0, -2.0]      # the best and the real one
    assert bank.stats["merged"] == 2


def test_merging_off_keeps_near_copies():
    s = SlamSettings(association="nn", hypotheses=3, hypothesis_margin_d2=9.0)
    recs = list(_sim_records(2))
    on = run_slam(recs, s)
    off = run_slam(recs, s.model_copy(update={"hypothesis_merge_d2": 0.0}))
    assert off.summary["hypotheses"]["merged"] == 0
    assert on.summary["hypotheses"]["merged"] > 0


def test_provisional_landmarks_do_not_tell_estimates_apart():
    """Two hypotheses that differ only in a landmark still provisional (not confirmed:
    it has moved nothing under the consider update) hold the same estimate; a
    confirmed landmark moved by 2σ does tell them apart."""
    from slamnav.slam.hypotheses import _same_estimate
    e = _two_scan_filter(confirm_after=2, provisional_update="consider")
    e.update(2.0, np.array([[o.range, o.bearing] for o in _obs(2.0, (0, 0, 0), [0, 1, 2])]))
    assert e.confirmed_mask().all()                         # each seen twice
    g = e.copy()
    g.update(3.0, np.array([[3.0, 0.2]]), assign=[-1])     # one landmark more
    assert g._n == e._n + 1 and not g.confirmed_mask()[-1]
    assert _same_estimate(e, g, 1.0) and _same_estimate(g, e, 1.0)
    _, _, covs = e.landmarks()
    g._x[3] += 2.0 * math.sqrt(covs[0, 0, 0])
    assert not _same_estimate(e, g, 1.0)


def test_near_copies_do_not_take_the_places_of_alternatives():
    """Pruning builds the candidates best first and drops a near-copy of one already
    kept at once: with room for two, the best and the real alternative (a new
    landmark) are kept, not the best and its copy (which a merge would then drop,
    leaving one)."""
    from slamnav.slam.hypotheses import _Hyp, _Segment, _slot_assignment
    pre = _two_scan_filter(hypotheses=2)
    z = np.array([[o.range, o.bearing] for o in _obs(2.0, (0, -1, 0), [1])])
    cont = pre.copy()
    slot_of = dict(cont._slot_of)
    own = _slot_assignment(cont.update(2.0, z), slot_of)
    assert own[0] >= 0
    h = _Hyp(cont, 0.0, _Segment(None))
    bank = HypothesisBank(pre.copy())
    cands = [(-10.0, 0, 0, h, None), (-9.0, 0, 1, h, list(own)), (-8.0, 0, 2, h, [-1])]
    bank._prune(cands, {0: pre}, 2.0, z, {})
    assert [h.score for h in bank.hyps] == [10.0, 8.0]
    assert bank.hyps[1].ekf._n == cont._n + 1
    assert bank.stats["merged"] == 1 and bank.stats["kept"] == 1
