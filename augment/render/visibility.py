"""Why a landmark is or is not seen: the ``occluded_by`` code of each point, from its landmark ray.

Every landmark gets one ray from the camera centre towards it, continued through eyelash cards (see
``arrays.cast_through_lashes``). The code names what the first surface in front of the point is; a
point is *visible* when the code is ``VISIBLE`` or a see-through class (eyelashes, single hair
below), which never hide a point; hair hides it only where it is dense (code 3):

====  ============  ==========================================================================
code  name          meaning
====  ============  ==========================================================================
 0    visible       nothing lies in front of the point
 1    self          the face, head or body itself (cheek, nose, back of the head, collar …) hides it
 2    lashes        an eyelash card lies in front; lashes never hide, so the point is visible
 3    hair          hair covers at least half of the point's pixel in front of it (``render.hair``:
                   a ray bundle over the pixel); sparser strands do not hide a point (code 0); an opaque
                   accessory or occluder in front of the point takes precedence
 4    accessory     opaque glasses frames, sunglass lenses, headwear, face masks (classes 15-17)
 5    occluder      other scene geometry (``environment_xml`` shapes; hands and props, class 18)
 6    out_of_frame  behind the camera or outside the image (takes precedence over the rest)
====  ============  ==========================================================================

Attached meshes (``scene.attached``) report the code of their segmentation class
(``ATTACHED_CODES``); one that does not hide points (a clear lens) is crossed by landmark rays like
a lash card and leaves no trace: a point seen through clear glasses is ``visible``.
"""

from __future__ import annotations

import numpy as np

from ..rig.model import PART_ID

VISIBLE, SELF, LASHES, HAIR, ACCESSORY, OCCLUDER, OUT_OF_FRAME = range(7)
OCCLUDED_BY_NAMES: dict[int, str] = {VISIBLE: "visible", SELF: "self", LASHES: "lashes", HAIR: "hair",
                                     ACCESSORY: "accessory", OCCLUDER: "occluder", OUT_OF_FRAME: "out_of_frame"}
SEE_THROUGH = (VISIBLE, LASHES)
"""Codes of visible points."""
ATTACHED_CODES: dict[int, int] = {15: ACCESSORY, 16: ACCESSORY, 17: ACCESSORY, 18: OCCLUDER, 19: SELF, 20: SELF}
"""occluded_by code of an attached mesh's segmentation class (glasses, headwear, face mask, occluder;
clothing and body skin are the subject's own body, so ``SELF``);
classes not listed count as ``OCCLUDER``."""
HIDE_COVERAGE = 0.5
"""Hair hides a point when it covers at least this fraction of the point's pixel (``render.hair``)."""
OCCLUSION_EPS_M = 0.002
"""A surface hides a point only when the ray meets it more than this in front of the point."""


def occluded_by(hit: dict[str, np.ndarray], distance: np.ndarray, eps: np.ndarray, in_frame: np.ndarray,
                triangle_parts: np.ndarray, hair_coverage: np.ndarray | None = None,
                hide_coverage: float = HIDE_COVERAGE) -> np.ndarray:
    """(N,) int8 codes of N landmark rays.

    hit: the rays' records after crossing the lashes (``any``: something was hit, ``valid``: a rig
    triangle, ``triangle``, ``t``, ``lash``: a lash card was crossed on the way); distance: (N,) camera
    centre to point; eps: (N,) how far in front of the point the rig's own surface must be to hide it
    (other geometry: ``OCCLUSION_EPS_M``); in_frame: (N,) bool; triangle_parts: (F,) rig part id per
    triangle. ``hit["attached_code"]`` (optional): the code of the attached mesh hit, 0 elsewhere.
    hair_coverage: (N,) fraction of each point's pixel that hair covers in front of it;
    at ``hide_coverage`` or more the point is hidden by hair, unless the face itself hides it (SELF:
    it would be hidden without the hair too). The rays' records have passed through hair strands.
    """
    part = triangle_parts[np.maximum(hit["triangle"], 0)]
    on_rig = hit["valid"] & (hit["t"] < distance - eps)
    other = hit["any"] & ~hit["valid"] & (hit["t"] < distance - OCCLUSION_EPS_M)
    if "hair" in hit:
        other &= hit["hair"] == 0
    code = np.full(len(distance), VISIBLE, np.int8)
    code[hit["lash"]] = LASHES
    code[other] = OCCLUDER
    if "attached_code" in hit:  # attached meshes name their own cause
        mine = other & (hit["attached_code"] > 0)
        code[mine] = hit["attached_code"][mine]
    if hair_coverage is not None:  # dense hair hides what an accessory or occluder does not already
        code[(hair_coverage >= hide_coverage) & np.isin(code, SEE_THROUGH)] = HAIR
    code[on_rig] = SELF
    code[on_rig & (part == PART_ID["eyelashes"])] = LASHES  # lash layers beyond the crossed ones
    code[~in_frame] = OUT_OF_FRAME
    return code


def visible(code: np.ndarray) -> np.ndarray:
    """(N,) bool: the point is seen (nothing but see-through classes lies in front of it)."""
    return np.isin(code, SEE_THROUGH)


EYE_SEE_THROUGH_PARTS = ("iris", "pupil")
"""Parts a ray to an iris or pupil centre passes through without the centre being hidden (with the
cornea: the eye shell's triangles inside the cornea disc)."""
EYE_CENTRE_EPS_M = 1e-4
"""Occlusion tolerance of iris and pupil centres: they lie on no opaque surface, and a closed lid's skin
passes as little as 1.3 mm in front of the pupil centre (built-in head), inside ``OCCLUSION_EPS_M``."""


def eye_centre_occluded_by(hit: dict[str, np.ndarray], distance: np.ndarray, in_frame: np.ndarray,
                           triangle_parts: np.ndarray, triangle_cornea: np.ndarray) -> np.ndarray:
    """(N,) int8 codes of N rays to iris or pupil centres, which lie inside the eye, behind the
    cornea: a first hit on the cornea, the iris or the pupil leaves the centre visible (``LASHES``
    if lashes were crossed on the way); the eyelids, the rest of the eyeball, the face and other
    geometry hide it as for any landmark. Arguments as ``occluded_by``; triangle_cornea: (F,) bool."""
    code = occluded_by(hit, distance, np.full(len(distance), EYE_CENTRE_EPS_M), in_frame, triangle_parts)
    tri = np.maximum(hit["triangle"], 0)
    eye = np.isin(triangle_parts[tri], [PART_ID[p] for p in EYE_SEE_THROUGH_PARTS]) | triangle_cornea[tri]
    through = hit["valid"] & eye & (code == SELF)
    code[through] = np.where(hit["lash"][through], LASHES, VISIBLE)
    return code
