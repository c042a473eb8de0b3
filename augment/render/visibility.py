"""Why a landmark is or is not seen: the ``occluded_by`` code of each point, from its landmark ray.

Every landmark gets one ray from the camera centre towards it, continued through eyelash cards (see
``arrays.cast_through_lashes``). The code names what the first surface in front of the point is; a
point is *visible* when the code is ``VISIBLE`` or a see-through class (eyelashes, single hair
below), which never hide a point; hair hides it only where it is dense (code 3):

====  ============  ==========================================================================
code  name          meaning
====  ============  ==========================================================================
 0    visible       nothing lies in front of the point
 1    self          the face or head itself (cheek, nose, back of the head …) hides it
 2    lashes        an eyelash card lies in front; lashes never hide, so the point is visible
 3    hair          hair covers at least half of the point's pixel in front of it (``render.hair``:
                   a ray bundle over the pixel); sparser strands do not hide a point (code 0)
 4    accessory     glasses, headwear, garments (reserved: no accessory geometry yet)
 5    occluder      other scene geometry (``environment_xml`` shapes, hands, props)
 6    out_of_frame  behind the camera or outside the image (takes precedence over the rest)
====  ============  ==========================================================================
"""

from __future__ import annotations

import numpy as np

from ..rig.model import PART_ID

VISIBLE, SELF, LASHES, HAIR, ACCESSORY, OCCLUDER, OUT_OF_FRAME = range(7)
OCCLUDED_BY_NAMES: dict[int, str] = {VISIBLE: "visible", SELF: "self", LASHES: "lashes", HAIR: "hair",
                                     ACCESSORY: "accessory", OCCLUDER: "occluder", OUT_OF_FRAME: "out_of_frame"}
SEE_THROUGH = (VISIBLE, LASHES)
"""Codes of visible points."""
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
    triangle. hair_coverage: (N,) fraction of each point's pixel that hair covers in front of it;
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
    if hair_coverage is not None:
        code[hair_coverage >= hide_coverage] = HAIR
    code[on_rig] = SELF
    code[on_rig & (part == PART_ID["eyelashes"])] = LASHES  # lash layers beyond the crossed ones
    code[~in_frame] = OUT_OF_FRAME
    return code


def visible(code: np.ndarray) -> np.ndarray:
    """(N,) bool: the point is seen (nothing but see-through classes lies in front of it)."""
    return np.isin(code, SEE_THROUGH)
