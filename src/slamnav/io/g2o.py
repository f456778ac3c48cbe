"""2-D g2o graphs: an event log as VERTEX_SE2 / VERTEX_XY / EDGE_SE2 / EDGE_SE2_XY.

Written so that g2o and GTSAM's ``readG2o`` read it:

* ``VERTEX_SE2 i x y θ`` — one per keyframe (:func:`slamnav.smoothing.build_graph`),
  ids 0..K-1, at the dead-reckoning (or given) poses;
* ``VERTEX_XY j x y`` — one per landmark, ids K.., at its first sighting;
* ``EDGE_SE2 i j dx dy dθ I11 I12 I13 I22 I23 I33`` — the composed odometry
  increment with the upper triangle of its information matrix (in the increment's
  body tangent space, which is what g2o's SE2 error and GTSAM's Pose2 both use);
* ``EDGE_SE2_XY i j x y I11 I12 I22`` — a range-bearing observation turned into
  the landmark's position in the ROBOT frame (sensor offset applied), information
  ``(J R Jᵀ)⁻¹`` with J the polar-to-Cartesian Jacobian.

:func:`read_g2o` reads a 2-D graph (these records, GTSAM's ``BR`` and g2o's ``FIX``),
checked, with the line of any bad record in its error;
:func:`slamnav.smoothing.posegraph.solve_pose_graph` solves it (``slamnav slam
GRAPH.g2o``).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import LogFormatError
from ..geometry.se2 import compose
from ..smoothing.backend import vector_to_tangent
from .atomic import write_text
from .files import MAX_ID, MAX_LINE_BYTES, MAX_MAGNITUDE, bounded_lines, open_binary

__all__ = ["write_g2o", "g2o_text", "read_g2o", "is_g2o", "polar_to_robot", "log_to_g2o"]


def polar_to_robot(z, R, offset):
    """A (range, bearing) observation as a point in the robot frame, with covariance.

    Parameters
    ----------
    z : ndarray, shape (2,)
        (range m, bearing rad) in the sensor frame.
    R : ndarray, shape (2, 2)
        Its covariance (range first).
    offset : ndarray, shape (3,)
        Sensor pose in the robot frame.

    Returns
    -------
    p : ndarray, shape (2,), m
    C : ndarray, shape (2, 2), m²
    """
    r, b = float(z[0]), float(z[1])
    c, s = math.cos(offset[2]), math.sin(offset[2])
    rot = np.array([[c, -s], [s, c]])
    q = np.array([r * math.cos(b), r * math.sin(b)])
    J = rot @ np.array([[math.cos(b), -r * math.sin(b)], [math.sin(b), r * math.cos(b)]])
    return rot @ q + np.asarray(offset[:2], float), J @ R @ J.T


def g2o_text(graph, R, offset=(0.0, 0.0, 0.0), key_poses=None, landmarks="xy") -> str:
    """The g2o text of a :class:`slamnav.smoothing.PoseGraph`.

    Parameters
    ----------
    graph : PoseGraph
        Observations with ``obs_id < 0`` are left out.
    R : ndarray, shape (2, 2)
        Range-bearing covariance, diag(σ_r², σ_b²).
    offset : (3,)
        Sensor pose in the robot frame.
    key_poses : ndarray, shape (K, 3), optional
        Vertex positions (default: dead reckoning from the origin).
    landmarks : {"xy", "br"}
        Landmark edges as g2o's ``EDGE_SE2_XY`` (which GTSAM's ``readG2o`` skips), or as
        GTSAM's ``BR i j bearing range σ_bearing σ_range`` (read as
        BearingRangeFactor2D; exact without a sensor offset, else the robot-frame
        bearing and range of the point with σ from the diagonal of the propagated
        covariance).
    """
    off = np.asarray(offset, float)
    K = graph.n_keys
    if key_poses is None:
        key_poses = np.zeros((K, 3))
        for k in range(K - 1):
            key_poses[k + 1] = compose(key_poses[k], graph.delta[k])
    lines = [f"VERTEX_SE2 {k} {p[0]:.9g} {p[1]:.9g} {p[2]:.9g}" for k, p in enumerate(key_poses)]
    lm = sorted({int(j) for j in graph.obs_id if j >= 0})
    vid = {j: K + n for n, j in enumerate(lm)}
    first = {}
    for k, j, z in zip(graph.obs_key, graph.obs_id, graph.obs_z):
        if j >= 0 and int(j) not in first:
            p, _ = polar_to_robot(z, R, off)
            x = key_poses[k]
            c, s = math.cos(x[2]), math.sin(x[2])
            first[int(j)] = (x[0] + c * p[0] - s * p[1], x[1] + s * p[0] + c * p[1])
    lines += [f"VERTEX_XY {vid[j]} {first[j][0]:.9g} {first[j][1]:.9g}" for j in lm]
    for k in range(K - 1):
        d = graph.delta[k]
        info = np.linalg.inv(vector_to_tangent(graph.delta_cov[k], float(d[2]))
                             + np.eye(3) * 1e-15)
        tri = " ".join(f"{info[i, j]:.9g}" for i, j in ((0, 0), (0, 1), (0, 2), (1, 1),
                                                          (1, 2), (2, 2)))
        lines.append(f"EDGE_SE2 {k} {k + 1} {d[0]:.9g} {d[1]:.9g} {d[2]:.9g} {tri}")
    for k, j, z in zip(graph.obs_key, graph.obs_id, graph.obs_z):
        if j < 0:
            continue
        p, C = polar_to_robot(z, R, off)
        if landmarks == "br":
            if not off.any():
                b, r, sb, sr = z[1], z[0], math.sqrt(R[1, 1]), math.sqrt(R[0, 0])
            else:
                r = math.hypot(p[0], p[1])
                b = math.atan2(p[1], p[0])
                J = np.array([[p[0] / r, p[1] / r], [-p[1] / r ** 2, p[0] / r ** 2]])
                Cz = J @ C @ J.T
                sr, sb = math.sqrt(Cz[0, 0]), math.sqrt(Cz[1, 1])
            lines.append(f"BR {k} {vid[int(j)]} {b:.12g} {r:.12g} {sb:.9g} {sr:.9g}")
            continue
        info = np.linalg.inv(C)
        lines.append(f"EDGE_SE2_XY {k} {vid[int(j)]} {p[0]:.9g} {p[1]:.9g} "
                     f"{info[0, 0]:.9g} {info[0, 1]:.9g} {info[1, 1]:.9g}")
    return "\n".join(lines) + "\n"


def write_g2o(path, graph, R, offset=(0.0, 0.0, 0.0), key_poses=None, landmarks="xy") -> int:
    """Write :func:`g2o_text` atomically; returns the number of records."""
    text = g2o_text(graph, R, offset, key_poses, landmarks)
    write_text(path, text)
    return text.count("\n")


_FIELDS = {"VERTEX_SE2": 5, "VERTEX_XY": 4, "EDGE_SE2": 12, "EDGE_SE2_XY": 8, "BR": 7}
#: record -> (kind of its first vertex, kind of its second)
_ENDS = {"EDGE_SE2": ("pose", "pose"), "EDGE_SE2_XY": ("pose", "point"),
         "BR": ("pose", "point")}
#: g2o's record fixing vertices (the gauge): ``FIX id [id ...]``
_FIX = "FIX"


def _g2o_id(tok, path, n):
    if not tok.isdigit() or int(tok) > MAX_ID:
        raise LogFormatError(f"vertex id {tok!r} is not a non-negative integer",
                             path=str(path), line=n)
    return int(tok)


def _info(a, dim, path, n):
    """The symmetric matrix of an upper triangle, checked positive definite."""
    M = np.zeros((dim, dim))
    M[np.triu_indices(dim)] = a
    M = M + np.triu(M, 1).T
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        raise LogFormatError("information matrix is not positive definite",
                             path=str(path), line=n) from None
    return M


def read_g2o(path):
    """Read a 2-D g2o graph, checked.

    Records: ``VERTEX_SE2 id x y θ``, ``VERTEX_XY id x y``, ``EDGE_SE2 i j dx dy dθ``
    + the upper triangle of the 3×3 information matrix, ``EDGE_SE2_XY i j x y`` + the
    2×2 one, GTSAM's ``BR i j bearing range σ_bearing σ_range``, and ``FIX id ...``
    (vertices held at their initial value). ``#`` starts a comment.

    Returns
    -------
    dict
        ``poses`` {id: (3,)}, ``points`` {id: (2,)}, ``edges`` list of
        (i, j, delta (3,), info (3, 3)), ``point_edges`` list of (i, j, xy (2,),
        info (2, 2)), ``br_edges`` list of (i, j, (bearing, range), (σ_b, σ_r)),
        ``fixed`` list of ids.

    Raises
    ------
    LogFormatError
        With the file and line: an unknown record, a wrong field count, a non-numeric,
        non-finite or out-of-range field, a vertex id that is not a non-negative
        integer or is given twice, an information matrix that is not positive
        definite, a σ ≤ 0, an edge from a vertex to itself or to a vertex that does
        not exist or is of the wrong kind; a vertex not connected by edges to a fixed
        one (the lowest pose id when nothing is fixed).
    """
    out = {"poses": {}, "points": {}, "edges": [], "point_edges": [], "br_edges": [],
           "fixed": []}
    line_of: dict[int, int] = {}
    edge_lines: list[tuple[str, int, int, int]] = []   # kind, i, j, line
    fix_lines: list[tuple[int, int]] = []

    def fail(msg, n):
        raise LogFormatError(msg, path=str(path), line=n)

    for n, line in enumerate(_lines(path), start=1):
        f = line.split("#", 1)[0].split()
        if not f:
            continue
        kind = f[0]
        if kind == _FIX:
            if len(f) < 2:
                fail("FIX needs at least one vertex id", n)
            for tok in f[1:]:
                fix_lines.append((_g2o_id(tok, path, n), n))
            continue
        if kind not in _FIELDS:
            fail(f"unknown g2o record {kind!r} (2-D: {', '.join(_FIELDS)}, {_FIX})", n)
        if len(f) != _FIELDS[kind]:
            fail(f"{kind} needs {_FIELDS[kind] - 1} fields, got {len(f) - 1}", n)
        n_ids = 1 if kind.startswith("VERTEX") else 2
        ids = [_g2o_id(tok, path, n) for tok in f[1:1 + n_ids]]
        try:
            v = [float(x) for x in f[1 + n_ids:]]
        except ValueError:
            fail("non-numeric field", n)
        if not all(math.isfinite(x) and abs(x) <= MAX_MAGNITUDE for x in v):
            fail(f"non-finite or out-of-range field (|value| > {MAX_MAGNITUDE:g})", n)
        if n_ids == 1:
            if ids[0] in line_of:
                fail(f"vertex {ids[0]} already defined on line {line_of[ids[0]]}", n)
            line_of[ids[0]] = n
            if kind == "VERTEX_SE2":
                out["poses"][ids[0]] = np.array(v)
            else:
                out["points"][ids[0]] = np.array(v)
            continue
        i, j = ids
        if i == j:
            fail(f"edge from vertex {i} to itself", n)
        edge_lines.append((kind, i, j, n))
        if kind == "EDGE_SE2":
            out["edges"].append((i, j, np.array(v[:3]), _info(v[3:], 3, path, n)))
        elif kind == "EDGE_SE2_XY":
            out["point_edges"].append((i, j, np.array(v[:2]), _info(v[2:], 2, path, n)))
        else:
            if v[1] <= 0 or v[2] <= 0 or v[3] <= 0:
                fail("BR needs range > 0, σ_bearing > 0 and σ_range > 0", n)
            out["br_edges"].append((i, j, np.array(v[:2]), np.array(v[2:4])))
    _check_graph(out, line_of, edge_lines, fix_lines, path)
    return out


def _lines(path):
    """The file's lines as text, each at most MAX_LINE_BYTES (so /dev/zero or a binary
    file is refused at once instead of read whole); a last line without newline is fine
    (GTSAM's example files end so)."""
    with open_binary(path, LogFormatError, "g2o file") as fh:
        for n, raw in bounded_lines(fh, path, LogFormatError, "a g2o graph"):
            try:
                yield raw.decode("utf-8")
            except UnicodeDecodeError:
                raise LogFormatError("not UTF-8 text", path=str(path), line=n) from None


def _check_graph(out, line_of, edge_lines, fix_lines, path):
    """Edges join existing vertices of the right kind; every vertex reaches the gauge."""
    kind_of = {**{i: "pose" for i in out["poses"]}, **{j: "point" for j in out["points"]}}
    for kind, i, j, n in edge_lines:
        for v, want in zip((i, j), _ENDS[kind]):
            if v not in kind_of:
                raise LogFormatError(f"{kind} refers to vertex {v}, which no VERTEX "
                                     f"record defines", path=str(path), line=n)
            if kind_of[v] != want:
                raise LogFormatError(f"{kind} needs a {want} vertex, {v} is a "
                                     f"{kind_of[v]}", path=str(path), line=n)
    for v, n in fix_lines:
        if v not in kind_of:
            raise LogFormatError(f"FIX of vertex {v}, which no VERTEX record defines",
                                 path=str(path), line=n)
    if not out["poses"]:
        raise LogFormatError("no VERTEX_SE2 record", path=str(path))
    out["fixed"] = sorted({v for v, _ in fix_lines})
    # union-find: a vertex the edges do not tie to a fixed vertex leaves the
    # least-squares problem singular (its own gauge)
    parent = {v: v for v in kind_of}

    def root(v):
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for _, i, j, _n in edge_lines:
        parent[root(i)] = root(j)
    anchors = {root(v) for v in (out["fixed"] or [min(out["poses"])])}
    loose = sorted(v for v in kind_of if root(v) not in anchors)
    if loose:
        raise LogFormatError(f"vertex {loose[0]} (and {len(loose) - 1} more) is not "
                             f"connected by edges to a fixed vertex (the lowest pose id "
                             f"when no FIX record)", path=str(path), line=line_of[loose[0]])


def is_g2o(path) -> bool:
    """Whether ``path`` looks like a g2o graph: a ``.g2o`` name, or a first record
    that is a g2o one (VERTEX_*, EDGE_*, FIX) rather than an event-log record."""
    from pathlib import Path
    p = Path(path)
    if p.suffix.lower() == ".g2o":
        return True
    try:
        with open(p, "rb") as fh:
            for _ in range(1000):
                raw = fh.readline(MAX_LINE_BYTES + 1)
                if not raw or len(raw) > MAX_LINE_BYTES:
                    return False        # the event-log reader names what is wrong
                f = raw.split(b"#", 1)[0].split()
                if f:
                    return f[0].startswith((b"VERTEX_", b"EDGE_")) or f[0] == _FIX.encode()
    except OSError:
        return False
    return False


def log_to_g2o(records, path, settings=None, landmarks="xy") -> dict:
    """Write the graph of an event log's records as g2o.

    Landmark ids: the OBS ids when the log carries them (or ``settings.association`` is
    ``"known"``), else the EKF front-end's association. Vertices at dead reckoning from
    ``settings.initial_pose`` (a dataset's start in its ground-truth frame).

    Parameters
    ----------
    records : sequence of Record
    path : path
    settings : SlamSettings, optional
        Noise and association (PARAM records fill the noise it leaves unset).
    landmarks : {"xy", "br"}
        See :func:`g2o_text`.

    Returns
    -------
    dict
        Counts: poses, landmarks, odometry, observations; and the association used.
    """
    from ..config.slam import SlamSettings
    from ..slam import resolve_settings
    from ..smoothing import EkfFrontend, build_graph
    from ..types import Obs

    records = list(records)
    s = settings if settings is not None else SlamSettings()
    if settings is None and any(isinstance(r, Obs) and r.id is not None for r in records):
        s = s.model_copy(update={"association": "known"})
    s, _ = resolve_settings(records, s)
    fe = None if s.association == "known" else EkfFrontend(s)
    graph = build_graph(records, s, frontend=fe)
    if fe is not None:
        graph.obs_id[~np.isin(graph.obs_id, list(fe.confirmed_ids()))] = -1
    R = np.diag([s.sigma_range_m ** 2, s.sigma_bearing_rad ** 2])
    kp = np.zeros((graph.n_keys, 3))
    kp[0] = s.initial_pose
    for k in range(graph.n_keys - 1):
        kp[k + 1] = compose(kp[k], graph.delta[k])
    write_g2o(path, graph, R, s.sensor_offset, key_poses=kp, landmarks=landmarks)
    return {"poses": graph.n_keys, "landmarks": len({int(j) for j in graph.obs_id if j >= 0}),
            "odometry": graph.n_keys - 1, "observations": int(np.sum(graph.obs_id >= 0)),
            "association": s.association}
