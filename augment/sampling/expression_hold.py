"""A held expression: a smile that one sequence keeps on top of its motion (``performance.expression_hold``).

Why: the performances behind the motion are speech and slates, nearly straight-faced, while people in
photographs mostly smile. Measured on 68-point labels (``benchmarks/eval/expression_stats.py``): the
mouth corners sit above the lip centre line by a median 0.055 inter-ocular distances in HELEN and
AFW, and by -0.003 in recipes/sim2real.yaml's frames before this layer; the widest tenth of mouths
spans 0.77 IOD there against 0.67 here. A tracker trained on the straight faces misses smiles (the
worst HELEN predictions of the sim2real benchmark are toothy smiles).

The hold is a constant offset in the rig's ARKit expression weights, added to every frame before
the weight layer's bound to [0, 1] (``run.weight_layer``), so the motion goes on underneath it: a
person talking while smiling. A Duchenne smile raises the lip corners (mouthSmile), the cheeks
(cheekSquint) and a little of the lower lids (eyeSquint); an open smile also parts the lips over the
teeth (jawOpen, mouthUpperUp, mouthLowerDown). Left and right differ by up to ``asymmetry``.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

SMILE = {"mouthSmile": 1.0, "cheekSquint": 0.6, "eyeSquint": 0.3}
"""Weight per unit amplitude of each paired (_L/_R) channel of a closed smile."""
OPEN_SMILE = {"jawOpen": 0.25, "mouthUpperUp": 0.35, "mouthLowerDown": 0.3}
"""Added for an open smile, per unit amplitude (jawOpen is unpaired)."""


def _channel_index(names: Sequence[str]) -> dict[str, int]:
    index = {n: i for i, n in enumerate(names)}
    for n in list(index):  # ARKit's "Left"/"Right" spelling as well as ICT's "_L"/"_R"
        for long, short in (("Left", "_L"), ("Right", "_R")):
            if n.endswith(long):
                index.setdefault(n[: -len(long)] + short, index[n])
    return index


def hold_offset(names: Sequence[str], amplitude: float, open_mouth: bool, asymmetry: float) -> np.ndarray:
    """(E,) float64 weight offset of a smile of ``amplitude`` over the rig's expression ``names``; the
    right side is scaled by ``1 + asymmetry`` (negative: the left is stronger). Channels the rig lacks
    are left out; a rig with no mouthSmile gets zeros."""
    index = _channel_index(names)
    out = np.zeros(len(names))
    shape = dict(SMILE, **(OPEN_SMILE if open_mouth else {}))
    for channel, gain in shape.items():
        if channel in index:  # unpaired
            out[index[channel]] += gain * amplitude
        for side, scale in (("_L", 1.0), ("_R", 1.0 + asymmetry)):
            if channel + side in index:
                out[index[channel + side]] += gain * amplitude * scale
    return out


def sample_hold(names: Sequence[str], rng: np.random.Generator, probability: float,
                amplitude: tuple[float, float], open_share: float, asymmetry: float
                ) -> tuple[np.ndarray, dict] | None:
    """The held expression of one sequence, ((E,) offset, JSON-ready record), or None (no hold).

    The same four numbers are drawn whatever the outcome, so the probability never shifts the other draws."""
    u, a, o, s = rng.uniform(size=4)
    if u >= probability:
        return None
    amp = float(amplitude[0] + a * (amplitude[1] - amplitude[0]))
    open_mouth = bool(o < open_share)
    asym = float((2.0 * s - 1.0) * asymmetry)
    record = {"kind": "open_smile" if open_mouth else "smile", "amplitude": round(amp, 4), "asymmetry": round(asym, 4)}
    return hold_offset(names, amp, open_mouth, asym), record
