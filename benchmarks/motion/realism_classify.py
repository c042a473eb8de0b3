"""Real-vs-generated classification for ``motion_realism.py``: run in the benchmark's own environment
(scikit-learn is no dependency of the package).

    python realism_classify.py FEATURES.npz OUT.json

FEATURES.npz: ``X`` (N, F) features, ``label`` (N,) 0 real / 1 other, ``group`` (N,) ints (takes for
real windows, sequences for generated ones), ``task`` (N,) the mode each non-real row belongs to
(real rows: "real"), ``names`` (F,) feature names, ``calibration`` (N,) 1 for held-out real takes.
For every task, real windows against that task's windows; the calibration task is held-out takes
against the training takes. 5-fold cross-validation grouped by take/sequence (stratified), balanced
accuracy of the pooled out-of-fold predictions, for logistic regression (standardised, class-balanced),
gradient boosting (class-balanced) and logistic regression on the pose features alone (mean, std).
"""

from __future__ import annotations

import json
import sys

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import balanced_accuracy_score, roc_auc_score
from sklearn.model_selection import StratifiedGroupKFold
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler


def models():
    return {"logistic": lambda: make_pipeline(StandardScaler(), LogisticRegression(C=0.1, class_weight="balanced",
                                                                                   max_iter=5000)),
            "boosting": lambda: HistGradientBoostingClassifier(max_iter=150, min_samples_leaf=5, class_weight="balanced",
                                                                   random_state=0)}


def cross_validated(X, y, groups, make) -> float:
    """Balanced accuracy of pooled out-of-fold predictions (5 folds grouped, fewer when groups are few)."""
    k = int(min(5, len(np.unique(groups[y == 0])), len(np.unique(groups[y == 1]))))
    pred = np.zeros_like(y)
    for train, test in StratifiedGroupKFold(k, shuffle=True, random_state=0).split(X, y, groups):
        pred[test] = make().fit(X[train], y[train]).predict(X[test])
    return float(balanced_accuracy_score(y, pred))


def top_features(X, y, names, n=8) -> list[list]:
    """Features whose single-feature ROC AUC is furthest from 0.5: [name, AUC]."""
    auc = np.array([roc_auc_score(y, X[:, j]) if np.ptp(X[:, j]) > 0 else 0.5 for j in range(X.shape[1])])
    order = np.argsort(-np.abs(auc - 0.5))[:n]
    return [[str(names[j]), round(float(auc[j]), 3)] for j in order]


def main() -> int:
    data = np.load(sys.argv[1], allow_pickle=False)
    X, task, group, names = data["X"], data["task"], data["group"], data["names"]
    calib = data["calibration"].astype(bool)
    pose = np.array([str(n).startswith(("mean:", "std:")) for n in names])
    real = task == "real"
    out = {}
    cases = {t: (real | (task == t), task != "real") for t in sorted(set(task.tolist()) - {"real"})}
    cases["calibration_held_out_vs_training"] = (real, calib)
    for name, (rows, positive) in cases.items():
        Xs, ys, gs = X[rows], positive[rows].astype(int), group[rows]
        row = {"n_real": int(np.sum(ys == 0)), "n_other": int(np.sum(ys == 1))}
        for m, make in models().items():
            row[m] = cross_validated(Xs, ys, gs, make)
        row["logistic_pose_only"] = cross_validated(Xs[:, pose], ys, gs, models()["logistic"])
        row["top_features_auc"] = top_features(Xs, ys, names)
        out[name] = row
        print(f"  {name:<34} logistic {row['logistic']:.3f}  boosting {row['boosting']:.3f}  "
              f"pose-only {row['logistic_pose_only']:.3f}  ({row['n_other']} vs {row['n_real']} real)", flush=True)
    with open(sys.argv[2], "w") as f:
        json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
