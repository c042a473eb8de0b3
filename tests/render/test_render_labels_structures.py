"""The 2D convention's brows and inner lips lie on what real label-pass renders show, on both rigs:
brow points on the strand brows' centre line, inner-lip points on the lips/mouth edge where the mouth
is open (also barely), upper and lower inner lips on one seam point where the lips meet."""

from __future__ import annotations

import numpy as np
import pytest

from augment.render import mitsuba as R
from augment.run.scene_build import scene_renderer
from augment.render.structures import brow_centre_rows, lip_edge_points, on_structures, opening_columns
from augment.scene.model import Camera, HairStyle, Light, Scene

SIZE = 160
BROWS, INNER = list(range(17, 27)), list(range(60, 68))
PAIRS = ((61, 67), (62, 66), (63, 65))
BROWS_ON = HairStyle(family="none", brow_strands=350, facial="none", seed=0)


@pytest.fixture(scope="module", params=["builtin", "ict"])
def rig(request):
    return request.getfixturevalue(f"render_{request.param}")


_RENDERERS: dict[tuple[int, float], R.FaceRenderer] = {}


def render(rig, yaw: float, jaw: float) -> dict[str, np.ndarray]:
    key = (id(rig), yaw)
    if key not in _RENDERERS:
        cam = Camera.orbit(0.6, yaw, 5.0, width=SIZE, height=SIZE, fov_deg=30.0)
        _RENDERERS[key] = scene_renderer(rig, Scene(cameras=(cam,), lights=(Light(kind="constant"),), spp=1,
                                                    hair=BROWS_ON))
    renderer = _RENDERERS[key]
    e = np.zeros(rig.n_expressions, np.float32)
    e[rig.expression_index("jawOpen")] = jaw
    return renderer.render_frame(rig.evaluate(None, e), rgb=False)["cam0"]


def brow_offsets(view: dict, key: str) -> np.ndarray:
    """Vertical px from each visible brow point of ``view[key]`` to the strand brow's centre line."""
    uv, fixed = view[key], view["landmarks_2d_fixed"]
    iod = float(np.linalg.norm(fixed[36] - fixed[45]))
    rows = brow_centre_rows(view["seg"], uv[BROWS], 0.2 * iod)
    keep = view["landmarks_visible"][BROWS] & np.isfinite(rows)
    return np.abs(uv[BROWS, 1] - rows)[keep]


@pytest.mark.parametrize("yaw", [0.0, 30.0])
def test_brow_points_lie_on_the_strand_brows_centre_line(rig, yaw):
    view = render(rig, yaw, 0.0)
    conv, fixed = brow_offsets(view, "landmarks_2d"), brow_offsets(view, "landmarks_2d_fixed")
    assert len(conv) >= 6, len(conv)  # most brow points see strands in their column
    assert conv.max() < 1.0, conv.round(2)
    # the fixed vertices lie below the strands (which grow upwards from them): what the convention corrects
    assert fixed.max() > 2.0, fixed.round(2)
    # only the rows move, and the brow keeps its order from the outer end inwards
    np.testing.assert_array_equal(view["landmarks_2d"][BROWS, 0], view["landmarks_2d_fixed"][BROWS, 0])


@pytest.mark.parametrize("yaw,jaw", [(0.0, 0.07), (0.0, 0.5), (30.0, 0.07), (30.0, 0.5)])
def test_inner_lip_points_lie_on_the_lips_mouth_edge_where_the_mouth_is_open(rig, yaw, jaw):
    view = render(rig, yaw, jaw)
    uv, seen = view["landmarks_2d"], view["landmarks_visible"]
    edge = lip_edge_points(view["seg"])
    opening = opening_columns(view["seg"], uv)
    on = [INNER[i] for i in range(8) if opening[i] and seen[INNER[i]]]
    assert len(on) >= 4 and {62, 66} <= set(on), on  # the mouth is open at least in the middle
    dist = np.sqrt(((uv[on, None] - edge[None]) ** 2).sum(axis=2)).min(axis=1)
    assert dist.max() < 1.0, dict(zip(on, dist.round(2)))
    # the upper inner lip stays above the lower one
    assert all(uv[a, 1] < uv[b, 1] for a, b in PAIRS if opening[a - 60] and opening[b - 60])


def test_closed_lips_put_upper_and_lower_inner_points_on_one_seam_point(rig):
    view = render(rig, 30.0, 0.0)
    uv = view["landmarks_2d"]
    opening = opening_columns(view["seg"], uv)
    closed = [(a, b) for a, b in PAIRS if not opening[a - 60] and not opening[b - 60]]
    assert closed, opening  # somewhere the lips meet
    for a, b in closed:  # the same point, up to float32 rounding
        assert np.abs(uv[a] - uv[b]).max() < 1e-3, (a, b, uv[a], uv[b])
        # on the seam between the two fixed vertices
        mid = 0.5 * (view["landmarks_2d_fixed"][a] + view["landmarks_2d_fixed"][b])
        assert np.abs(uv[a] - mid).max() < 1e-3


def test_without_a_segmentation_of_brows_or_mouth_only_closed_pairs_move():
    seg = np.ones((40, 40), np.uint8)
    uv = np.zeros((68, 2), np.float32)
    uv[36], uv[45] = (5.0, 10.0), (35.0, 10.0)
    uv[17:27] = np.stack([np.linspace(3, 37, 10), np.full(10, 5.0)], 1)
    uv[60:68] = [(12, 30), (15, 29.5), (20, 29.4), (25, 29.5), (28, 30), (25, 30.5), (20, 30.6), (15, 30.5)]
    out = on_structures(uv, uv, seg)
    np.testing.assert_array_equal(out[:60], uv[:60])
    np.testing.assert_allclose(out[[61, 62, 63]], out[[67, 66, 65]], rtol=0, atol=0)
    np.testing.assert_allclose(out[62], (20.0, 30.0), rtol=0, atol=1e-6)
