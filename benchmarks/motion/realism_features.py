"""Features of 4 s windows of blend weights, and the blink / dynamics / range summaries of
``motion_realism.py`` (numpy only: the classifier runs in its own environment)."""

from __future__ import annotations

import numpy as np

from augment.sampling.blinks import blink_events

FPS = 30.0
LOW_HZ, HIGH_HZ = 2.0, 5.0
"""Bands of the power ratio: (0, LOW_HZ] against [HIGH_HZ, Nyquist)."""
HIST_BINS_S = [0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 1.0, 3.0]


def eyelids(w: np.ndarray, names: list[str]) -> np.ndarray:
    return 0.5 * (w[:, names.index("eyeBlink_L")] + w[:, names.index("eyeBlink_R")])


def band_powers(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(low (E,), high (E,)) spectral power of each channel of a (T, E) window, mean removed."""
    spec = np.abs(np.fft.rfft(w - w.mean(0), axis=0)) ** 2
    f = np.fft.rfftfreq(len(w), 1.0 / FPS)
    return spec[(f > 0) & (f <= LOW_HZ)].sum(0), spec[f >= HIGH_HZ].sum(0)


def rising(b: np.ndarray, level: float = 0.5) -> int:
    c = b >= level
    return int(np.count_nonzero(c[1:] & ~c[:-1]))


def window_features(w: np.ndarray, names: list[str]) -> np.ndarray:
    """(5 E + 11,) features of one (T, E) window at FPS (order of ``feature_names``)."""
    vel, acc = np.diff(w, axis=0) * FPS, np.diff(w, 2, axis=0) * FPS ** 2
    low, high = band_powers(w)
    b = eyelids(w, names)
    ev = blink_events(b, FPS)
    jaw = w[:, names.index("jawOpen")]
    bacc = np.diff(b, 2) * FPS ** 2
    extra = [rising(b) / (len(b) / FPS / 60.0), b.max(), float(np.mean(b >= 0.5)), np.std(bacc),
             ev[:, 1].mean() if len(ev) else 0.0, ev[:, 3].mean() if len(ev) else 0.0,
             np.percentile(jaw, 95) - np.percentile(jaw, 5), np.std(np.diff(jaw) * FPS),
             np.std(np.diff(jaw, 2) * FPS ** 2), float(np.abs(np.diff(jaw) * FPS).max()), jaw.mean()]
    return np.concatenate([w.mean(0), w.std(0), vel.std(0), acc.std(0), np.log10((low + 1e-8) / (high + 1e-8)),
                           np.asarray(extra, np.float64)])


def feature_names(names: list[str]) -> list[str]:
    per = [f"{k}:{n}" for k in ("mean", "std", "vel_std", "acc_std", "low_high_log10") for n in names]
    return per + ["blinks_per_min", "eyelid_max", "eyelid_closed_share", "eyelid_acc_std", "blink_closing_s",
                  "blink_opening_s", "jaw_range_5_95", "jaw_vel_std", "jaw_acc_std", "jaw_speed_max", "jaw_mean"]


def blink_summary(windows: list[np.ndarray], names: list[str]) -> dict:
    """Blinks per minute (rising crossings of 0.5), peak, closing/opening 10-90 % durations and their histograms."""
    curves = [eyelids(w, names) for w in windows]
    minutes = sum(len(b) for b in curves) / FPS / 60.0
    ev = np.concatenate([blink_events(b, FPS) for b in curves]) if curves else np.zeros((0, 6))

    def q(x):
        return [round(float(v), 3) for v in np.percentile(x, [25, 50, 75])] if len(x) else None

    return {"blinks_per_min": sum(rising(b) for b in curves) / minutes, "measured_blinks": int(len(ev)),
            "peak_quartiles": q(ev[:, 4]), "peak_at_least_0_8": float(np.mean(ev[:, 4] >= 0.8)) if len(ev) else None,
            "closing_s_quartiles": q(ev[:, 1]), "opening_s_quartiles": q(ev[:, 3]),
            "closing_hist": np.histogram(ev[:, 1], HIST_BINS_S)[0].tolist(),
            "opening_hist": np.histogram(ev[:, 3], HIST_BINS_S)[0].tolist(),
            "eyelid_acc_std": float(np.std(np.concatenate([np.diff(b, 2) * FPS ** 2 for b in curves])))}


def dynamics_ratios(gen: list[np.ndarray], real: list[np.ndarray], names: list[str]) -> dict:
    """Per channel generated / real: velocity std, acceleration std, high-band share of power."""
    def stats(ws):
        vel = np.concatenate([np.diff(w, axis=0) for w in ws]) * FPS
        acc = np.concatenate([np.diff(w, 2, axis=0) for w in ws]) * FPS ** 2
        low, high = np.sum([band_powers(w) for w in ws], axis=0)
        return vel.std(0), acc.std(0), high / (low + high + 1e-12)

    g, r = stats(gen), stats(real)
    out = {}
    for key, a, b in zip(("vel_std", "acc_std", "high_share"), g, r):
        ratio = (a + 1e-6) / (b + 1e-6)
        order = np.argsort(ratio)
        out[key] = {"outside_1_5x": int(np.sum((ratio > 1.5) | (ratio < 1 / 1.5))),
                    "highest": {names[i]: round(float(ratio[i]), 2) for i in order[::-1][:5]},
                    "lowest": {names[i]: round(float(ratio[i]), 2) for i in order[:5]},
                    "per_channel": {n: round(float(x), 3) for n, x in zip(names, ratio)}}
    return out


def range_summary(unbounded: list[np.ndarray]) -> dict:
    """Weights fitted without bounds: share inside [-0.02, 1.02], share beyond [0, 1] by > 0.05, extremes."""
    w = np.concatenate(unbounded) if unbounded else np.zeros((0, 1))
    return {"inside_m0_02_1_02": float(np.mean((w >= -0.02) & (w <= 1.02))),
            "beyond_0_05": float(np.mean((w < -0.05) | (w > 1.05))), "min": float(w.min()), "max": float(w.max())}
