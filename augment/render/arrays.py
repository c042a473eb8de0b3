"""The Mitsuba-free half of a rendered frame: rays through pixel centres, label arrays from ray hits,
landmark labels, and the RGB post-process (exposure, white balance, denoising, background, sRGB).

``render.mitsuba`` casts the rays and path-traces; everything here is plain numpy on its results, so
it can be read and tested without a renderer.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .. import portable
from ..rig.model import N_LANDMARKS, PART_ID, FaceRig
from ..scene.model import Camera, Scene
from . import labels as L
from .materials import lash_opacity
from .backgrounds import composite
from .denoise import denoise
from .face_measures import face_boxes, openness
from .visibility import OCCLUSION_EPS_M, occluded_by, visible
from .landmarks_contour import CONTOUR, ON_SILHOUETTE, contour_lines, march
from .landmarks_dense import DenseLandmarks, dense_labels
from .landmarks_eyes import eye_centre_labels, eye_centres, eye_labels, eye_rings
from .structures import on_structures

GRAZING_EPS_M = 0.02       # occlusion tolerance of contour points on a silhouette edge (see landmark_targets)


def rotation_y(deg: float) -> np.ndarray:
    """(4, 4) rotation about the world's +y axis."""
    a = math.radians(deg)
    c, s = float(portable.cos(a)), float(portable.sin(a))
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]])


def blend_pose(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """Pose between a (s=0) and b (s=1): lerped translation, rotation projected back onto SO(3)."""
    m = np.asarray(a) * (1 - s) + np.asarray(b) * s
    u, _, vt = np.linalg.svd(m[:3, :3])
    m[:3, :3] = u @ vt
    return m


def pixel_centre_rays(cam: Camera, K: np.ndarray, R: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((H·W, 3) float32 origins, (H·W, 3) float32 unit world directions) through every pixel centre."""
    ys, xs = np.mgrid[0:cam.height, 0:cam.width]
    pix = np.stack([xs.ravel() + 0.5, ys.ravel() + 0.5, np.ones(xs.size)], 1)
    d = portable.matmul(portable.matmul(pix, L.inverse_intrinsics(K).T), R)
    d /= portable.norm(d, axis=1)[:, None]
    return np.broadcast_to(centre, d.shape).astype(np.float32), d.astype(np.float32)


def cast_through_lashes(cast: Callable[[np.ndarray, np.ndarray], dict[str, np.ndarray]], triangle_parts: np.ndarray,
                        origins: np.ndarray, dirs: np.ndarray, see_all: np.ndarray | None = None, rounds: int = 3,
                        see_all_rounds: int = 8) -> dict[str, np.ndarray]:
    """``cast`` (N, 3) rays (returning hit records with ``valid``, ``triangle``, ``t``, ``p``, ``uv``, ...),
    continuing them through transparent eyelash texels, as the RGB pass sees them, and through every
    eyelash hit for rays flagged in ``see_all`` (N,) (landmark rays). ``triangle_parts``: (F,) part id per
    rig triangle. Up to ``rounds`` layers of lashes are crossed, ``see_all_rounds`` for flagged rays
    (ICT's upper lashes stack four or more cards in front of the eye corners). Flagged rays also cross
    attached meshes whose hit record says ``see_through`` (clear lenses) and hair strands (records with
    ``hair``: (N,) class of the hair hit, 0 none). Adds ``lash`` (N,) bool: the ray crossed a lash card."""
    hit = cast(origins, dirs)
    lashes = PART_ID["eyelashes"]
    crossed = np.zeros(len(origins), bool)
    for layer in range(max(rounds, see_all_rounds if see_all is not None else 0)):
        tri = np.maximum(hit["triangle"], 0)
        on_lash = hit["valid"] & (triangle_parts[tri] == lashes)
        clear = np.zeros_like(on_lash)
        if layer < rounds:
            lash_idx = np.flatnonzero(on_lash)  # the opacity texture only where a lash card was hit
            clear[lash_idx] = lash_opacity(hit["uv"][lash_idx]) < 0.5
        if see_all is not None:
            clear |= (on_lash | hit.get("see_through", False) | (hit["hair"] > 0 if "hair" in hit else False)) & see_all
        if not clear.any():
            break
        crossed |= clear & on_lash
        idx = np.flatnonzero(clear)
        again = cast(hit["p"][idx] + dirs[idx] * 1e-5, dirs[idx])
        for key, value in again.items():
            if key == "t":
                value = value + hit["t"][idx] + 1e-5
            hit[key][idx] = value
    hit["lash"] = crossed
    return hit


def pixel_labels(hit: dict[str, np.ndarray], cam: Camera, R: np.ndarray, centre: np.ndarray,
                 triangle_class: np.ndarray, triangle_cornea: np.ndarray,
                 attached_class: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Per-pixel label images from one hit record per pixel centre (``valid``, ``triangle``, ``p``, ``n``,
    ``uv``, optionally ``attached`` and ``hair``; row-major): depth (camera z), camera-space normal,
    segmentation class, uv, world position. A pixel on an attached mesh (``attached`` >= 0) gets that mesh's
    class from ``attached_class`` (A,) and its surface's depth, normal and position (uv 0); a pixel on hair
    (``hair`` > 0) gets the hair class. Pixels that hit none of these are 0 everywhere. The hit arrays are
    overwritten."""
    on_rig = hit["valid"]
    hair = hit.get("hair", np.zeros(len(on_rig), np.uint8))
    H, W = cam.height, cam.width
    cls = np.zeros(len(on_rig), np.uint8)
    tri = hit["triangle"][on_rig]
    cls[on_rig] = np.where(triangle_cornea[tri], PART_ID["iris"] + 1, triangle_class[tri])
    ok = on_rig | (hair > 0)
    cls[hair > 0] = hair[hair > 0]
    if attached_class is not None and len(attached_class):
        on = hit["attached"] >= 0
        cls[on] = attached_class[hit["attached"][on]]
        ok = ok | on
    p = hit["p"]
    p[~ok] = 0.0
    depth = portable.matmul(p - centre.astype(np.float32), R[2].astype(np.float32))  # camera z = forward component
    depth[~ok] = 0.0
    normal = portable.matmul(hit["n"], R.T.astype(np.float32))
    normal[~ok] = 0.0
    uv = hit["uv"]
    uv[~on_rig] = 0.0
    return {"depth": depth.reshape(H, W), "normal": normal.reshape(H, W, 3), "seg": cls.reshape(H, W),
            "uv": uv.reshape(H, W, 2), "position": p.reshape(H, W, 3)}


def surface_normals(hit: dict[str, np.ndarray], triangles_of_interest: np.ndarray, world: np.ndarray,
                    triangles: np.ndarray, vertex_normals: np.ndarray) -> None:
    """Replace the hit normal ``n`` (N, 3) of rays that hit one of the (F,) bool ``triangles_of_interest``
    by the rig's own smooth normal there: ``vertex_normals`` (V, 3) of the (V, 3) posed ``world``
    interpolated at the hit point's barycentric coordinates in its (F, 3) ``triangles``. The renderer
    shades the iris with the corneal sphere's normals; the label is the surface the pixel shows, like its
    depth and position. Elementwise arithmetic only (the same bits on every CPU)."""
    tri = np.maximum(hit["triangle"], 0)
    idx = np.flatnonzero(hit["valid"] & triangles_of_interest[tri])
    if len(idx) == 0:
        return
    corners = triangles[hit["triangle"][idx]]
    a, b, c = (world[corners[:, k]].astype(np.float64) for k in range(3))
    e1, e2, d = b - a, c - a, hit["p"][idx].astype(np.float64) - a

    def dot(x, y):
        return x[:, 0] * y[:, 0] + x[:, 1] * y[:, 1] + x[:, 2] * y[:, 2]

    d11, d12, d22, d1, d2 = dot(e1, e1), dot(e1, e2), dot(e2, e2), dot(d, e1), dot(d, e2)
    den = np.maximum(d11 * d22 - d12 * d12, 1e-30)
    w1 = np.clip((d22 * d1 - d12 * d2) / den, 0.0, 1.0)
    w2 = np.clip((d11 * d2 - d12 * d1) / den, 0.0, 1.0 - w1)
    n = vertex_normals[corners].astype(np.float64)
    out = n[:, 0] * (1.0 - w1 - w2)[:, None] + n[:, 1] * w1[:, None] + n[:, 2] * w2[:, None]
    out = out / np.maximum(np.sqrt(dot(out, out)), 1e-12)[:, None]
    hit["n"][idx] = out.astype(np.float32)


def landmark_targets(rig: FaceRig, world: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((68 + C, 3) world points, (68 + C,) occlusion tolerance in metres) the label pass casts rays to:
    the rig's fixed landmark vertices, then the C contour points of the 2D annotation convention
    (``landmarks_contour.march``) seen from the camera centre (3,). world: (V, 3) posed vertices.

    A contour point on a silhouette edge is reached by a grazing ray, which can clip the cheek's own
    folds beside the point; only a part of the face more than ``GRAZING_EPS_M`` in front hides it."""
    contour, how = march(contour_lines(rig), world, rig.triangles, rig.landmarks, centre)
    eps = np.full(N_LANDMARKS + len(contour), OCCLUSION_EPS_M)
    eps[N_LANDMARKS:][how == ON_SILHOUETTE] = GRAZING_EPS_M
    return np.concatenate([world[rig.landmarks], contour]), eps


def landmark_labels(targets: np.ndarray, eps: np.ndarray, hit: dict[str, np.ndarray], triangle_parts: np.ndarray,
                    K: np.ndarray, R: np.ndarray, t: np.ndarray, cam: Camera,
                    hair_coverage: np.ndarray | None = None, seg: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Both 68-point sets, why each point is hidden, the camera and the face box, from the
    ``landmark_targets`` (68 + C, 3) and tolerances (68 + C,), the hit record of each one's ray from the
    camera centre (``cast_through_lashes``) and the rig's (F,) triangle parts.

    ``landmarks_2d`` follows the 2D annotation convention (contour points on the outline; with the
    frame's (H, W) segmentation ``seg``, brows and inner lips on what it shows: ``structures.on_structures``);
    ``landmarks_2d_fixed`` and the 3D points are the fixed vertices (see docs/labels.md).
    hair_coverage: (68 + C,) fraction of each point's pixel covered by hair in front of it (render.hair)."""
    # the fixed vertices projected on their own, as they always were (same arithmetic, same bits)
    uv, z = (np.concatenate(p) for p in zip(L.project(targets[:N_LANDMARKS], K, R, t),
                                             L.project(targets[N_LANDMARKS:], K, R, t)))
    frame = L.in_frame(uv, z, cam.width, cam.height)
    centre = -R.T @ t
    code = occluded_by(hit, np.linalg.norm(targets - centre, axis=1), eps, frame, triangle_parts, hair_coverage)
    conv = np.arange(N_LANDMARKS)
    conv[list(CONTOUR)] = N_LANDMARKS + np.arange(len(CONTOUR))  # the 2D convention's rows of targets
    lm = targets[:N_LANDMARKS]
    ext = np.eye(4)
    ext[:3, :3], ext[:3, 3] = R, t
    uv2d = uv[conv].astype(np.float32)
    if seg is not None:
        uv2d = on_structures(uv2d, uv[:N_LANDMARKS], seg)
    return {"landmarks_2d": uv2d, "landmarks_visible": visible(code[conv]),
            "landmarks_in_frame": frame[conv], "landmarks_occluded_by": code[conv],
            "landmarks_2d_fixed": uv[:N_LANDMARKS].astype(np.float32),
            "landmarks_visible_fixed": visible(code[:N_LANDMARKS]), "landmarks_in_frame_fixed": frame[:N_LANDMARKS],
            "landmarks_occluded_by_fixed": code[:N_LANDMARKS],
            "landmarks_3d_world": lm.astype(np.float32), "landmarks_3d_camera": L.to_camera(lm, R, t).astype(np.float32),
            "K": K, "R": R, "t": t, "extrinsics": ext,
            "face_bbox": L.bbox(uv[:N_LANDMARKS][z[:N_LANDMARKS] > 0], cam.width, cam.height),
            **face_boxes(uv2d, z[conv], cam.width, cam.height), **openness(lm)}


def point_targets(rig: FaceRig, world: np.ndarray, centre: np.ndarray, dense: DenseLandmarks | None
                  ) -> tuple[np.ndarray, np.ndarray, tuple[int, int, int]]:
    """Every point the label pass casts a ray to, from the camera centre (3,), for (V, 3) posed world
    vertices: ((M, 3) world points, (68 + C,) occlusion tolerances of the ``landmark_targets``, sizes
    (68 + C, 4, N) of its groups: the landmark targets, the ``eye_centres`` and the N dense points)."""
    lm, lm_eps = landmark_targets(rig, world, centre)
    eyes = eye_centres(eye_rings(rig), world)
    pts = np.zeros((0, 3)) if dense is None else dense.points(world, rig.triangles)
    return np.concatenate([lm, eyes, pts]), lm_eps, (len(lm), len(eyes), len(pts))


def point_labels(rig: FaceRig, world: np.ndarray, targets: np.ndarray, lm_eps: np.ndarray, sizes: tuple[int, int, int],
                 hit: dict[str, np.ndarray], triangle_cornea: np.ndarray, K: np.ndarray, R: np.ndarray, t: np.ndarray,
                 cam: Camera, pupil_fraction: float, hair_coverage: np.ndarray | None = None,
                 seg: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Landmark, eye and (when ``sizes[2]`` > 0) dense labels from the ``point_targets`` and the hit
    record of each target's ray (``cast_through_lashes``); triangle_cornea: (F,) bool; pupil_fraction:
    the scene material's painted pupil (``eye_labels``); hair_coverage: (M,) per target, or None
    (no hair): dense hair hides landmarks and dense points (``visibility.occluded_by``); seg: the
    frame's (H, W) segmentation, for the 2D convention's brows and inner lips (``landmark_labels``)."""
    ends = np.cumsum(sizes)
    group = [{k: v[a:b] for k, v in hit.items()} for a, b in zip((0, *ends[:-1]), ends)]
    cover = [None] * 3 if hair_coverage is None else np.split(hair_coverage, ends[:-1])
    lm, eyes, dense = np.split(targets, ends[:-1])
    parts = rig.triangle_parts
    out = landmark_labels(lm, lm_eps, group[0], parts, K, R, t, cam, cover[0], seg)
    out.update(eye_labels(eye_rings(rig), world, K, R, t, pupil_fraction))
    out.update(eye_centre_labels(eyes, group[1], parts, triangle_cornea, K, R, t, cam))
    if sizes[2]:
        out.update(dense_labels(dense, group[2], parts, K, R, t, cam, cover[2]))
    return out


def finish_rgb(rgba: np.ndarray, scene: Scene, white_balance: np.ndarray, background: np.ndarray | None,
               meter_ev: float = 0.0) -> dict[str, np.ndarray]:
    """(H, W, 4) accumulated linear render → exposure (``scene.exposure_ev`` plus the metered
    ``meter_ev``, see ``exposure``) and white balance, optional OIDN, the background (H, W, 3) unless
    the environment is visible, sRGB: ``rgb``, ``alpha``, ``rgb8`` (and ``denoised``)."""
    lin = rgba.copy()
    lin[..., :3] *= (2.0 ** (scene.exposure_ev + meter_ev)) * white_balance
    out: dict[str, np.ndarray] = {}
    if scene.denoise:
        clean = denoise(lin[..., :3])
        out["denoised"] = np.bool_(clean is not None)
        if clean is not None:
            lin[..., :3] = clean
    if scene.background.kind != "env":
        lin[..., :3] = composite(lin, background)
    out["rgb"] = np.ascontiguousarray(lin[..., :3])
    out["alpha"] = np.ascontiguousarray(lin[..., 3])
    out["rgb8"] = L.linear_to_srgb8(lin[..., :3])
    return out
