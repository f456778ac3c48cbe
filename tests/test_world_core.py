"""slamnav.world: World queries (clearance, occlusion, ray casting) and generators."""

import numpy as np
import pytest

from slamnav.config import Settings, load_settings
from slamnav.config.world import (ExplicitWorld, LShapeWorld, RandomLandmarksWorld,
                                  RandomObstaclesWorld, ThreeWallsWorld, UShapeWorld,
                                  WorldSettings)
from slamnav.errors import ConfigError
from slamnav.world import World, build_world, posts_on_segments


def _box_world():
    # a circle at (5, 0) r=1, a wall x=0 from y=2..4, a square polygon around (0, -5)
    return World(landmarks=np.array([[5.0, 0.0], [10.0, 10.0]]), landmark_radii=np.array([1.0, 0.0]),
                 segments=np.array([[0.0, 2.0, 0.0, 4.0]]),
                 polygons=(np.array([[-1.0, -6.0], [1.0, -6.0], [1.0, -4.0], [-1.0, -4.0]]),))


def test_world_defaults_and_immutability():
    w = World(landmarks=np.array([[1.0, 2.0], [3.0, 4.0]]))
    assert w.landmark_ids.tolist() == [0, 1] and w.landmark_radii.tolist() == [0.0, 0.0]
    with pytest.raises(ValueError):
        w.landmarks[0, 0] = 9.0
    with pytest.raises(ValueError):
        World(landmarks=np.zeros((2, 2)), landmark_ids=np.array([1, 1]))
    with pytest.raises(ValueError):
        World(landmarks=np.zeros((1, 2)), landmark_radii=np.array([-1.0]))


def test_world_pickles_read_only():
    import pickle
    w = build_world(ThreeWallsWorld(), np.random.default_rng(0))
    w2 = pickle.loads(pickle.dumps(w))
    assert np.array_equal(w.landmarks, w2.landmarks) and np.array_equal(w.segments, w2.segments)
    assert not w2.segments.flags.writeable and w2.bounds == w.bounds


def test_clearance_of_each_obstacle_kind():
    w = _box_world()
    pts = np.array([[5.0, 3.0],    # 3 from circle centre -> 2 (wall at 5 away)
                    [5.0, 0.5],    # inside the circle: -0.5
                    [-1.0, 3.0],   # 1 from the wall
                    [0.0, -5.0],   # polygon centre: -1 (inside)
                    [0.0, -8.0],   # 2 below the polygon
                    [10.0, 10.0]])  # a point landmark is no obstacle
    c = w.clearance(pts)
    assert c[:5] == pytest.approx([2.0, -0.5, 1.0, -1.0, 2.0])
    assert c[5] == pytest.approx(np.hypot(5.0, 10.0) - 1.0)
    assert np.all(np.isinf(World().clearance(np.zeros((3, 2)))))


def test_segment_blocked_by_each_obstacle_kind():
    w = _box_world()
    o = np.array([2.0, 0.0])
    assert w.segment_blocked(o, np.array([8.0, 0.0]))          # circle
    assert not w.segment_blocked(o, np.array([2.0, 8.0]))
    assert w.segment_blocked(np.array([-2.0, 3.0]), np.array([2.0, 3.0]))  # wall
    assert not w.segment_blocked(np.array([-2.0, 5.0]), np.array([2.0, 5.0]))
    assert w.segment_blocked(np.array([0.0, -2.0]), np.array([0.0, -8.0]))  # polygon
    # a target exactly on a wall (a post) is visible
    assert not w.segment_blocked(np.array([-2.0, 3.0]), np.array([0.0, 3.0]))


def test_blocked_many_ignores_the_targets_own_circle():
    w = _box_world()
    b = w.blocked_many(np.array([2.0, 0.0]), w.landmarks, ignore=np.array([0, 1]))
    assert b.tolist() == [False, False]
    b = w.blocked_many(np.array([2.0, 0.0]), w.landmarks)
    assert b[0]  # without ignore, a pole hides its own centre


def test_raycast_hits_the_nearest_surface():
    w = _box_world()
    r, row = w.raycast(np.array([2.0, 0.0]), np.array([0.0, np.pi / 2, np.pi, -np.pi / 2]),
                       max_range_m=20.0)
    assert r[0] == pytest.approx(2.0) and row[0] == 0       # circle front at x=4
    assert np.isinf(r[1]) and row[1] == -1                  # nothing up there
    assert np.isinf(r[2])
    assert np.isinf(r[3])
    r, row = w.raycast(np.array([-2.0, 3.0]), np.array([0.0]))
    assert r[0] == pytest.approx(2.0) and row[0] == -1      # wall
    r, _ = w.raycast(np.array([0.0, 0.0]), np.array([-np.pi / 2]))
    assert r[0] == pytest.approx(4.0)                       # polygon top edge
    # reflectors: a point landmark becomes a disc only when asked
    r, row = w.raycast(np.array([10.0, 5.0]), np.array([np.pi / 2]), point_radius_m=0.1)
    assert r[0] == pytest.approx(4.9) and row[0] == 1
    r, _ = w.raycast(np.array([10.0, 5.0]), np.array([np.pi / 2]), max_range_m=4.0,
                     point_radius_m=0.1)
    assert np.isinf(r[0])


def test_raycast_matches_clearance_along_random_rays():
    rng = np.random.default_rng(2)
    w = build_world(RandomObstaclesWorld(k=20), rng)
    origin = np.array([0.0, 0.0])
    if w.clearance(origin[None])[0] < 0:
        origin = np.array([10.5, 10.5])
    ang = np.linspace(-np.pi, np.pi, 360, endpoint=False)
    r, _ = w.raycast(origin, ang)
    hit = np.isfinite(r)
    pts = origin + r[hit, None] * np.column_stack([np.cos(ang[hit]), np.sin(ang[hit])])
    assert hit.sum() > 100
    assert np.allclose(w.clearance(pts), 0.0, atol=1e-9)  # every hit is on a surface
    # and the free part of each ray has positive clearance
    mid = origin + 0.5 * r[hit, None] * np.column_stack([np.cos(ang[hit]), np.sin(ang[hit])])
    assert np.all(w.clearance(mid) > 0)


def test_landmark_index():
    w = World(landmarks=np.zeros((3, 2)) + np.arange(3)[:, None], landmark_ids=np.array([7, 3, 5]))
    assert w.landmark_index([3, 5, 7, 9]).tolist() == [1, 2, 0, -1]


# --- generators ---------------------------------------------------------------------

@pytest.mark.parametrize("n", [20, 40, 80])
def test_random_landmarks_count_separation_area_and_seed(n):
    s = RandomLandmarksWorld(n=n, min_separation_m=1.0, keepout=[(0.0, 0.0)], keepout_radius_m=2.0)
    w = build_world(s, np.random.default_rng(1))
    assert w.n_landmarks == n and w.landmark_ids.tolist() == list(range(n))
    d = np.hypot(*(w.landmarks[:, None, :] - w.landmarks[None, :, :]).transpose(2, 0, 1))
    assert d[~np.eye(n, dtype=bool)].min() >= 1.0
    assert np.all(np.abs(w.landmarks) <= 10.0)
    assert np.all(np.hypot(*w.landmarks.T) >= 2.0)
    w2 = build_world(s, np.random.default_rng(1))
    w3 = build_world(s, np.random.default_rng(2))
    assert np.array_equal(w.landmarks, w2.landmarks) and not np.array_equal(w.landmarks, w3.landmarks)


def test_random_landmarks_with_radii_are_poles():
    s = RandomLandmarksWorld(n=30, radius_range_m=(0.1, 0.4), min_separation_m=0.5)
    w = build_world(s, np.random.default_rng(3))
    assert np.all((w.landmark_radii >= 0.1) & (w.landmark_radii <= 0.4))
    c, r = w.circles
    gaps = np.hypot(*(c[:, None] - c[None]).transpose(2, 0, 1)) - r[:, None] - r[None]
    assert gaps[~np.eye(30, dtype=bool)].min() >= 0.5


@pytest.mark.parametrize("k", [20, 30])
def test_random_obstacles(k):
    w = build_world(RandomObstaclesWorld(k=k, keepout=[(-9.0, -9.0)], keepout_radius_m=1.0),
                    np.random.default_rng(4))
    assert w.n_landmarks == k and np.all(w.landmark_radii >= 0.3)
    assert w.clearance(np.array([[-9.0, -9.0]]))[0] >= 1.0 - 1e-12


def test_too_many_landmarks_is_a_config_error():
    with pytest.raises(ConfigError, match="cannot place"):
        build_world(RandomLandmarksWorld(n=500, area=(0, 0, 5, 5), min_separation_m=1.0),
                    np.random.default_rng(0))


def test_posts_every_spacing_along_walls():
    p = posts_on_segments(np.array([[0.0, 0.0, 4.0, 0.0], [4.0, 0.0, 4.0, 2.5]]), 1.0)
    # 5 posts on the first wall, the corner shared, 3 more on the second (spacing 0.833)
    assert len(p) == 8
    assert np.allclose(p[:5], np.column_stack([np.arange(5.0), np.zeros(5)]))
    assert np.allclose(p[-1], [4.0, 2.5])
    gaps = np.hypot(*np.diff(p[4:], axis=0).T)
    assert np.all(gaps <= 1.0 + 1e-12)


def test_three_walls():
    w = build_world(ThreeWallsWorld(area=(0, 0, 20, 10), wall_fraction=0.6), np.random.default_rng(0))
    assert w.segments.shape == (3, 4)
    assert np.allclose(w.segments[:, 0], [5.0, 10.0, 15.0])
    assert np.allclose(w.segments[0, [1, 3]], [0.0, 6.0]) and np.allclose(w.segments[1, [1, 3]], [4.0, 10.0])
    # every post lies on a wall, and walls are mappable: posts at most 1 m apart
    assert np.allclose(w.clearance(w.landmarks), 0.0)
    assert w.n_landmarks == 3 * 7
    assert w.bounds == (0.0, 0.0, 20.0, 10.0)


def test_u_shape_opens_where_asked():
    w = build_world(UShapeWorld(centre=(0, 0), width_m=4, depth_m=3, opening_rad=np.pi),
                    np.random.default_rng(0))
    assert w.segments.shape == (3, 4)
    # from inside the cup, the way out (towards -x) is free, the other three are walls
    o = np.array([-1.0, 0.0])
    assert not w.segment_blocked(o, np.array([-10.0, 0.0]))
    for q in ([5.0, 0.0], [-1.0, 5.0], [-1.0, -5.0]):
        assert w.segment_blocked(o, np.array(q))
    assert np.allclose(w.clearance(w.landmarks), 0.0)
    lo = w.bounds
    assert lo[0] < -3 - 4 and lo[2] > 0 + 4  # content bounding box + 5 m margin


def test_l_shape():
    w = build_world(LShapeWorld(corner=(1, 1), leg_a_m=3, leg_b_m=2, heading_rad=0.0),
                    np.random.default_rng(0))
    assert np.allclose(w.segments, [[1, 1, 4, 1], [1, 1, 1, 3]])
    assert w.n_landmarks == 4 + 2  # corner shared


def test_explicit_world_with_polygon_posts():
    s = ExplicitWorld(landmarks=[(5, 5), (6, 6)], landmark_radii=[0.5, 0.0], landmark_ids=[10, 11],
                      polygons=[[(0, 0), (2, 0), (2, 2), (0, 2)]], bounds=(-1, -1, 8, 8))
    w = build_world(s, np.random.default_rng(0))
    assert w.landmark_ids[:2].tolist() == [10, 11] and w.landmark_ids[2] == 12
    assert w.n_landmarks == 2 + 8
    assert w.clearance(np.array([[1.0, 1.0]]))[0] == pytest.approx(-1.0)
    w2 = build_world(s.model_copy(update={"posts": False}), np.random.default_rng(0))
    assert w2.n_landmarks == 2


class _Scenario(Settings):
    world: WorldSettings = RandomLandmarksWorld()


@pytest.mark.parametrize("data, words", [
    ({"world": {"kind": "u_shape", "width_m": -1}}, "greater than 0"),
    ({"world": {"kind": "blob"}}, "u_shape"),
    ({"world": {"kind": "random_landmarks", "area": [0, 0, -1, 1]}}, "xmax > xmin"),
    ({"world": {"kind": "random_landmarks", "radius_range_m": [0.5, 0.1]}}, "radius_range_m"),
    ({"world": {"kind": "explicit", "landmarks": [[0, 0]], "landmark_radii": [1, 2]}}, "entries"),
    ({"world": {"kind": "explicit", "polygons": [[[0, 0], [1, 1]]]}}, "at least 3"),
    ({"world": {"kind": "l_shape", "cornr": [0, 0]}}, "unknown key"),
])
def test_bad_world_settings(data, words):
    with pytest.raises(ConfigError) as ei:
        load_settings(_Scenario, data, source="s.toml")
    assert str(ei.value).startswith("s.toml: world") and words in str(ei.value)
