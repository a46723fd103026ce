"""Pre-processing of the planar point cloud (paper sec. 6.2, Algorithms 2 and 3).

Algorithm 2 drops the points behind the re-planning point ``p_s`` (negative x in the tangent
frame at ``p_s``, eq. 53). Algorithm 3 orders the rest: a radius graph of the points (KD-tree,
neighbours within ``N_J``), its minimum spanning tree, and the longest branch (most points) from
``p_s`` found by breadth-first search; what is not on it (outliers, other blobs) is discarded.
``p_s`` is rarely within ``N_J`` of a boundary point (at first sight of the spill it can be
metres away), so it is linked explicitly (docs/reference.md): to its ``link_k`` nearest points
rather than the single nearest, so that one outlier near ``p_s`` cannot cut it off from the
boundary (the minimum spanning tree keeps the shortest of those links that it needs). Everything
is sparse: O(K log K), no K x K matrix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree
from scipy.spatial import cKDTree


def remove_behind(points: np.ndarray, p_s, psi_s: float) -> np.ndarray:
    """Algorithm 2: the points with ``X°x = [cos psi_s, sin psi_s] . (X - p_s) >= 0`` (eq. 53)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    d = pts - np.asarray(p_s, dtype=float)
    ahead = d[:, 0] * math.cos(psi_s) + d[:, 1] * math.sin(psi_s) >= 0.0
    return pts[ahead]


@dataclass
class OrderedPoints:
    """The ordered chain from ``p_s`` (row 0 is ``p_s`` itself) and bookkeeping for reports."""

    points: np.ndarray  # (K, 2), starts with p_s
    discarded: int  # input points not on the chain
    link_m: float  # length of the explicit link from p_s to its nearest point [m]


def _chain(pred: np.ndarray, leaf: int) -> list[int]:
    chain = []
    node = leaf
    while node >= 0:
        chain.append(node)
        node = pred[node]
    return chain[::-1]


def _spanning_tree(pts: np.ndarray, p_s: np.ndarray, radius_m: float, link_k: int):
    """The radius graph of the points plus ``p_s`` (node 0) linked to its ``link_k`` nearest,
    and its minimum spanning tree. ``None`` when ``p_s`` has no neighbour at all."""
    tree = cKDTree(pts)
    pairs = tree.query_pairs(radius_m, output_type="ndarray")
    link_d, nearest = tree.query(p_s, k=min(link_k, len(pts)))
    link_d, nearest = np.atleast_1d(link_d), np.atleast_1d(nearest)
    found = (nearest < len(pts)) & np.isfinite(link_d)  # the tree pads missing neighbours
    if not found.any():
        return None
    link_d, nearest = link_d[found], nearest[found]
    n = len(pts) + 1  # node 0 is p_s, node j + 1 is pts[j]
    i = np.concatenate((np.zeros(len(nearest), dtype=np.intp), pairs[:, 0] + 1))
    j = np.concatenate((nearest + 1, pairs[:, 1] + 1))
    all_nodes = np.vstack((p_s, pts))
    w = np.linalg.norm(all_nodes[i] - all_nodes[j], axis=1) + 1e-9  # 0 would mean "no edge"
    graph = sp.coo_matrix((w, (i, j)), shape=(n, n)).tocsr()
    return all_nodes, minimum_spanning_tree(graph), int(nearest[0]) + 1, float(link_d[0])


def _depths_and_arms(order, pred, all_nodes, split: int, inside_point, side_check_m: float):
    """Depth of every node in the tree from ``p_s``, and (with a side hint) the arm of the
    boundary it lies on as seen from the point nearest p_s: the boundary's two directions there
    fall on either side of the line from that point into the spill. A node inherits its
    parent's arm; the arms are decided at ``side_check_m`` from the split, clear of the noise
    around it. Breadth-first order puts every parent before its children."""
    n = len(all_nodes)
    depth = np.zeros(n, dtype=np.int64)
    arm = np.zeros(n, dtype=np.int8)
    if inside_point is not None:
        inward = np.asarray(inside_point, dtype=float) - all_nodes[split]
        rel = all_nodes - all_nodes[split]
        sign = np.sign(inward[0] * rel[:, 1] - inward[1] * rel[:, 0]).astype(np.int8)
        far = np.hypot(rel[:, 0], rel[:, 1]) >= side_check_m
    for node in order[1:]:
        parent = pred[node]
        depth[node] = depth[parent] + 1
        if inside_point is not None:
            arm[node] = arm[parent] if arm[parent] else (sign[node] if far[node] else 0)
    return depth, arm


def order_points(
    points: np.ndarray,
    p_s,
    radius_m: float,
    inside_point=None,
    spill_side: str = "right",
    side_check_m: float = 3.0,
    link_k: int = 8,
) -> OrderedPoints:
    """Algorithm 3. ``inside_point`` (a point inside the spill), when given, picks among the
    longest branches one along which the spill lies on ``spill_side`` of the direction of travel.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    p_s = np.asarray(p_s, dtype=float)
    if len(pts) == 0:
        return OrderedPoints(p_s[None, :].copy(), 0, math.nan)
    built = _spanning_tree(pts, p_s, radius_m, link_k)
    if built is None:
        return OrderedPoints(p_s[None, :].copy(), len(pts), math.inf)
    all_nodes, mst, split, link_m = built
    order, pred = breadth_first_order(mst, 0, directed=False, return_predecessors=True)
    pred = np.where(pred < 0, -1, pred)
    depth, arm = _depths_and_arms(order, pred, all_nodes, split, inside_point, side_check_m)
    reached = order[1:]
    if inside_point is not None:
        want = 1 if spill_side == "right" else -1  # spill on the right: inward x travel > 0
        reached = reached[arm[reached] == want]
    if len(reached) == 0:
        return OrderedPoints(p_s[None, :].copy(), len(pts), link_m)
    chain = _chain(pred, int(reached[np.argmax(depth[reached])]))
    return OrderedPoints(all_nodes[chain], len(pts) - (len(chain) - 1), link_m)


def bounded_join(
    ordered: np.ndarray, heading: float, max_join_deg: float, tangent_m: float = 3.0
) -> np.ndarray:
    """Beyond the paper: when the chain starts abeam of ``p_s`` (the chord to its first point
    more than ``max_join_deg`` off the chain's own direction there, over ``tangent_m``),
    ``ordered`` (``p_s`` first, then the chain) without the chain's first points, up to the
    first one whose chord is within ``max_join_deg`` of both ``heading`` and the chain. Seen
    from a drone flying at the edge, the chain starts beside ``p_s`` and runs away at a right
    angle: a fit through its first point turns 90 degrees within metres (a kink, refused
    plan after plan). On the edge, the chord runs along the chain and nothing is dropped; in
    a corner ahead the first point's chord is along the chain too, so the corner is kept.
    Unchanged when no point within twice the first one's distance (plus ``tangent_m``)
    qualifies: a join farther along is across a bay, not beside ``p_s``."""
    pts = np.asarray(ordered, dtype=float)
    if len(pts) < 3:
        return pts
    p_s, chain = pts[0], pts[1:]
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(chain, axis=0).T))))
    ahead = np.minimum(np.searchsorted(s, s + tangent_m), len(chain) - 1)
    tangent = chain[ahead] - chain
    tangent[ahead == np.arange(len(chain))] = np.nan  # the last metres: no direction of their own
    chord = chain - p_s
    cos_limit = math.cos(math.radians(max_join_deg))
    h = np.array([math.cos(heading), math.sin(heading)])
    with np.errstate(invalid="ignore", divide="ignore"):
        chord_n = np.hypot(*chord.T)
        along_edge = np.einsum("ij,ij->i", chord, tangent) / (chord_n * np.hypot(*tangent.T))
        along_heading = chord @ h / chord_n
    if not along_edge[0] < cos_limit:
        return pts  # not abeam (or the chain too short to tell)
    # the join abeam of an edge o metres off is about o along it (a chord of 1.4 o): farther,
    # the chain has left the edge beside p_s (round a bay or a crease) and is not joined
    reach = 2.0 * chord_n[0] + tangent_m
    ok = np.flatnonzero((along_edge >= cos_limit) & (along_heading >= cos_limit))
    if len(ok) == 0 or chord_n[ok[0]] > reach:
        return pts
    return np.vstack((p_s, chain[int(ok[0]) :]))


def finite_points(points) -> np.ndarray:
    """``points`` as ``(N, 2)`` floats without the rows holding NaN or an infinity."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2) if np.size(points) else np.zeros((0, 2))
    return pts[np.isfinite(pts).all(axis=1)]
