"""How well ``--rooms auto`` found the rooms: scores of a segmentation against true outlines.

Truth is a list of rooms (name, type, polygon [m]) and doors (room, hallway, centre
[m]), as ``truth.json`` of :func:`panav.synth.synthesize` has them, or as a user's
hand-drawn rooms file gives them. Every true room is matched to the found region that
covers most of it; scores are over cells of the segmentation's grid:

* room IoU: |true ∩ found| / |true ∪ found| per true non-hallway room (its mean, and
  the share of rooms at IoU >= 0.5);
* corridor IoU: the same for the union of all hallways against the union of all found
  hallway segments (S3DIS splits corridors arbitrarily, so segments are not matched
  one to one);
* door recall: the share of true doors with a found door passage within
  ``door_match_m`` that joins the true room's region to a hallway; door precision: the
  share of found door passages that are such a match for some true door.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

door_match_m = 0.6  # [m] a found door passage this close to a true door's centre finds it


@dataclass(frozen=True)
class SegmentationScores:
    """Scores of one segmentation (see the module docstring).

    Attributes
    ----------
    mean_room_iou, share_iou_50, corridor_iou, door_recall, door_precision : float
        In [0, 1].
    rooms_true, rooms_found, hallways_true, hallways_found, doors_true, doors_found : int
    room_iou : dict
        True room name -> IoU.
    match : dict
        True room name -> the found region covering most of it (None: none).
    """

    mean_room_iou: float
    share_iou_50: float
    corridor_iou: float
    door_recall: float
    door_precision: float
    rooms_true: int
    rooms_found: int
    hallways_true: int
    hallways_found: int
    doors_true: int
    doors_found: int
    room_iou: dict
    match: dict

    def to_dict(self) -> dict:
        d = asdict(self)
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in d.items()} | {
            "room_iou": {k: round(v, 4) for k, v in self.room_iou.items()}, "match": dict(self.match)}


def rasterise(polygons: list[np.ndarray], grid) -> np.ndarray:
    """Index (int32 (H, W), -1 none) of the first polygon (K, 2) [m] holding each cell centre."""
    from ..ingest.scan import points_in_polygon

    H, W = grid.shape
    out = np.full((H, W), -1, np.int32)
    for k, poly in enumerate(polygons):  # loop over polygons, vectorised over the cells of their boxes
        poly = np.asarray(poly, np.float64)
        (xlo, ylo), (xhi, yhi) = poly.min(axis=0), poly.max(axis=0)
        r_top, c_lo = grid.world_to_cell(xlo, yhi)  # row 0 is north
        r_bot, c_hi = grid.world_to_cell(xhi, ylo)
        rlo, rhi = max(0, int(r_top)), min(H - 1, int(r_bot))
        clo, chi = max(0, int(c_lo)), min(W - 1, int(c_hi))
        if rlo > rhi or clo > chi:
            continue
        rr, cc = np.mgrid[rlo:rhi + 1, clo:chi + 1]
        x, y = grid.cell_to_world(rr.ravel(), cc.ravel())
        inside = points_in_polygon(np.column_stack([x, y]), poly).reshape(rr.shape)
        sub = out[rlo:rhi + 1, clo:chi + 1]
        sub[inside & (sub < 0)] = k
    return out


def score_segmentation(seg, truth_rooms: list[dict], truth_doors: list[dict], *,
                       offset_m=(0.0, 0.0)) -> SegmentationScores:
    """Scores of a :class:`~panav.maps.segment.Segmentation` against true rooms and doors.

    Parameters
    ----------
    seg : Segmentation
    truth_rooms : list of dict
        ``{"name", "type", "footprint_m" or "polygon": [[x, y], ...]}`` [m], scan frame.
    truth_doors : list of dict
        ``{"room", "hallway", "center_m": [x, y]}`` [m], scan frame.
    offset_m : (float, float), keyword-only
        The scan's shift to the map frame (scene ``offset_m``): map = scan - offset.

    Returns
    -------
    SegmentationScores
    """
    return score_rooms(seg.labels, seg.grid, [(r.name, r.type) for r in seg.regions],
                       [(p.a, p.b, p.kind, p.center_m) for p in seg.passages], truth_rooms, truth_doors,
                       offset_m=offset_m)


def score_rooms(labels: np.ndarray, grid, regions: list[tuple[str, str]], passages: list[tuple], truth_rooms,
                truth_doors, *, offset_m=(0.0, 0.0)) -> SegmentationScores:
    """:func:`score_segmentation` of any room raster: ``labels`` (int32 (H, W), index into ``regions``, -1 none) on
    ``grid``, ``regions`` (name, type), ``passages`` (a, b, kind, (x, y) [m] map frame) - e.g. a map bundle's
    ``room_id`` and rooms with the passages its scene.json ``segmentation`` lists."""
    off = np.asarray(offset_m[:2], np.float64)
    polys = [np.asarray(r.get("footprint_m", r.get("polygon")), np.float64) - off for r in truth_rooms]
    true = rasterise(polys, grid)
    found = labels
    n_found = len(regions)
    is_hall_t = np.array([r["type"] == "hallway" for r in truth_rooms])
    is_hall_f = np.array([t == "hallway" for _, t in regions] + [False])
    # overlap counts of (true, found) pairs
    both = (true >= 0) & (found >= 0)
    key = true[both].astype(np.int64) * (n_found + 1) + found[both]
    uk, cnt = np.unique(key, return_counts=True)
    t_area = np.bincount(true[true >= 0], minlength=len(truth_rooms))
    f_area = np.bincount(found[found >= 0], minlength=n_found)
    best = np.full(len(truth_rooms), -1)
    best_n = np.zeros(len(truth_rooms), np.int64)
    for k, c in zip(uk.tolist(), cnt.tolist()):  # loop over overlapping pairs
        t, f = divmod(k, n_found + 1)
        if c > best_n[t]:
            best[t], best_n[t] = f, c
    iou = {}
    for t, r in enumerate(truth_rooms):  # loop over true rooms
        if is_hall_t[t]:
            continue
        f = best[t]
        iou[r["name"]] = 0.0 if f < 0 else float(best_n[t] / (t_area[t] + f_area[f] - best_n[t]))
    vals = np.array(list(iou.values())) if iou else np.zeros(1)
    th = is_hall_t[true] & (true >= 0)
    fh = is_hall_f[found] & (found >= 0)
    union = int((th | fh).sum())
    corridor = float((th & fh).sum() / union) if union else 1.0
    # doors
    names = {n: i for i, (n, _) in enumerate(regions)}
    region_of = {r["name"]: int(best[t]) for t, r in enumerate(truth_rooms)}
    door_passages = [(a, b, c) for a, b, kind, c in passages if kind == "door"]
    used = set()
    hit = 0
    for d in truth_doors:  # loop over true doors
        want = region_of.get(d["room"], -1)
        c = np.asarray(d["center_m"], np.float64) - off
        for k, (pa, pb, pc) in enumerate(door_passages):
            a, b = names[pa], names[pb]
            if want not in (a, b) or not (is_hall_f[a] or is_hall_f[b]):
                continue
            if np.hypot(*(np.asarray(pc) - c)) <= door_match_m:
                hit += 1
                used.add(k)
                break
    recall = hit / len(truth_doors) if truth_doors else 1.0
    precision = len(used) / len(door_passages) if door_passages else 1.0
    return SegmentationScores(float(vals.mean()), float(np.mean(vals >= 0.5)), corridor, float(recall),
                              float(precision), int((~is_hall_t).sum()), int((~is_hall_f[:-1]).sum()),
                              int(is_hall_t.sum()), int(is_hall_f[:-1].sum()), len(truth_doors), len(door_passages),
                              iou, {r["name"]: (regions[best[t]][0] if best[t] >= 0 else None)
                                    for t, r in enumerate(truth_rooms)})


ipa_free_level = 250  #: ipa_room_segmentation's evaluation: ground-truth pixels >= this are free
ipa_min_pixels = 100  #: rooms and segments of at most this many pixels are left out of the scores


@dataclass(frozen=True)
class IpaScores:
    """Scores of a segmentation against an ipa_room_segmentation ground truth, as that suite computes them.

    Attributes
    ----------
    recall : float
        Mean over true rooms of (largest overlap with one segment) / (true room's area).
    precision : float
        Mean over segments of (largest overlap with one true room) / (segment's area).
    matched_share : float
        Share of true rooms with a segment at IoU >= 0.5.
    n_true, n_found : int
        True rooms and segments scored (more than :data:`ipa_min_pixels` pixels).
    """

    recall: float
    precision: float
    matched_share: float
    n_true: int
    n_found: int

    def to_dict(self) -> dict:
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def ipa_truth_rooms(gt: np.ndarray) -> np.ndarray:
    """int32 (H, W) room label per pixel of a ``*_gt_segmentation.png`` (0 none): the 8-connected components of
    pixels >= :data:`ipa_free_level`, those of at most :data:`ipa_min_pixels` pixels dropped."""
    from scipy import ndimage

    a = np.asarray(gt)
    if a.ndim == 3:
        a = a[..., :3].mean(axis=2) if a.shape[2] >= 3 else a[..., 0]
    lab, n = ndimage.label(a >= ipa_free_level, structure=np.ones((3, 3), bool))
    size = np.bincount(lab.ravel(), minlength=n + 1)
    keep = size > ipa_min_pixels
    keep[0] = False
    table = np.zeros(n + 1, np.int32)
    table[keep] = np.arange(1, int(keep.sum()) + 1)
    return table[lab]


def score_ipa(labels: np.ndarray, truth: np.ndarray) -> IpaScores:
    """Score segment labels (int (H, W), < 0 or 0 none... any value < 0 is none) against
    :func:`ipa_truth_rooms` labels (int (H, W), 0 none), on the same pixels.

    Segments are counted on the pixels they cover (restrict them to the map's free space first,
    as ipa's segmentations are); those of at most :data:`ipa_min_pixels` pixels are left out.
    """
    seg = np.asarray(labels, np.int64)
    seg = np.where(seg >= 0, seg + 1, 0)
    t = np.asarray(truth, np.int64)
    if seg.shape != t.shape:
        raise ValueError(f"labels {seg.shape} and truth {t.shape} differ in shape")
    ns, nt = int(seg.max()) + 1, int(t.max()) + 1
    both = (seg > 0) & (t > 0)
    inter = np.bincount(seg[both] * nt + t[both], minlength=ns * nt).reshape(ns, nt).astype(np.float64)
    s_area = np.bincount(seg.ravel(), minlength=ns).astype(np.float64)
    t_area = np.bincount(t.ravel(), minlength=nt).astype(np.float64)
    s_ok = np.flatnonzero(s_area > ipa_min_pixels)
    s_ok = s_ok[s_ok > 0]
    t_ok = np.flatnonzero(t_area > 0)
    t_ok = t_ok[t_ok > 0]
    if not t_ok.size:
        raise ValueError("the ground truth has no room")
    sub = inter[np.ix_(s_ok, t_ok)]
    recall = float(np.mean(sub.max(axis=0, initial=0) / t_area[t_ok]))
    precision = float(np.mean(sub.max(axis=1) / s_area[s_ok])) if s_ok.size else 0.0
    union = s_area[s_ok][:, None] + t_area[t_ok][None, :] - sub
    iou = np.where(union > 0, sub / np.maximum(union, 1), 0.0)
    matched = float(np.mean(iou.max(axis=0, initial=0) >= 0.5))
    return IpaScores(recall, precision, matched, int(t_ok.size), int(s_ok.size))
