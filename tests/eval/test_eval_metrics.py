"""Landmark metrics against hand-computed values on tiny arrays."""

from __future__ import annotations

import numpy as np
import pytest

from augment.eval import metrics


def _face() -> np.ndarray:
    """(1, 68, 2): right eye at (0, 0), left eye at (10, 0), chin (8) at (6, 8), the rest at (0, 0).
    Inter-ocular = inter-pupil = 10, box 10 x 8 (diagonal sqrt(164))."""
    gt = np.zeros((1, 68, 2))
    gt[0, 42:48] = (10.0, 0.0)
    gt[0, 8] = (6.0, 8.0)
    return gt


def test_normalisers():
    gt = _face()
    assert metrics.inter_ocular(gt)[0] == pytest.approx(10.0, abs=1e-12)
    assert metrics.inter_pupil(gt)[0] == pytest.approx(10.0, abs=1e-12)
    assert metrics.box_diagonal(gt)[0] == pytest.approx(np.sqrt(164.0), abs=1e-12)


def test_nme_constant_offset():
    gt = _face()
    pred = gt + np.array([3.0, 4.0])  # every point 5 px off
    assert metrics.nme(pred, gt, "inter_ocular")[0] == pytest.approx(0.5, abs=1e-12)
    assert metrics.nme(pred, gt, "inter_pupil")[0] == pytest.approx(0.5, abs=1e-12)
    assert metrics.nme(pred, gt, "box_diagonal")[0] == pytest.approx(5.0 / np.sqrt(164.0), abs=1e-12)


def test_regions():
    gt = _face()
    pred = gt.copy()
    pred[0, 48:68, 1] += 2.0  # only the mouth's 20 points, 2 px each
    s = metrics.summary(pred, gt)
    assert s["nme_inter_ocular"] == pytest.approx(2.0 * 20 / 68 / 10.0, abs=1e-12)
    assert s["nme_regions"]["mouth"] == pytest.approx(0.2, abs=1e-12)
    for region in ("jaw", "brows", "nose", "eyes"):
        assert s["nme_regions"][region] == 0.0


def test_failure_rate_and_auc():
    e = np.array([0.02, 0.05, 0.12])
    assert metrics.failure_rate(e) == pytest.approx(1 / 3, abs=1e-12)
    assert metrics.auc(e, 0.10) == pytest.approx((0.08 + 0.05) / 3 / 0.10, abs=1e-12)
    assert metrics.auc(e, 0.08) == pytest.approx((0.06 + 0.03) / 3 / 0.08, abs=1e-12)
    grid = np.linspace(0.0, 0.10, 100_001)  # the CED integrated numerically agrees
    assert np.trapezoid(metrics.ced(e, grid), grid) / 0.10 == pytest.approx(metrics.auc(e, 0.10), abs=1e-4)
    assert metrics.auc(np.zeros(4), 0.08) == 1.0 and metrics.auc(np.full(4, 0.2), 0.08) == 0.0


def test_summary_over_faces():
    gt = np.concatenate([_face(), 2.0 * _face()])  # second face twice as large: IOD 20
    pred = gt + np.array([0.0, 1.0])
    s = metrics.summary(pred, gt)
    assert s["n_faces"] == 2
    assert s["per_face"] == pytest.approx([0.1, 0.05], abs=1e-12)
    assert s["nme_inter_ocular"] == pytest.approx(0.075, abs=1e-12)
    assert s["failure_rate_10"] == 0.0  # 0.1 is not above 10 %
    assert s["auc_10"] == pytest.approx((0.0 + 0.05) / 2 / 0.10, abs=1e-12)


def test_shape_errors():
    with pytest.raises(ValueError, match="68, 2"):
        metrics.point_errors(np.zeros((1, 5, 2)), np.zeros((1, 5, 2)))
