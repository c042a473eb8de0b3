"""A head's appearance as plain data: per-vertex colours for the small parts, UV skin maps for the skin.

``head_appearance`` is computed once per sequence on the rest mesh (identity applied, neutral
expression) in rig coordinates, so colours and maps ride along with the vertices when they move.

Eyes: an eyeball's shell is the ``sclera`` part; in front of the iris ring, inside its limbus, the
shell is clear cornea (``cornea`` weight 1, ``eyes.cornea_weight``) through which the ``iris`` part
shows. The iris is a UV texture (``eyes.iris_map``); its per-vertex colour (by angle from the eye's
+z axis: pupil, fibres, limbal ring) remains for renders without maps. The sclera reddens towards
the corners.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import portable
from ...rig.model import PART_ID, FaceRig
from ..model import HairStyle, Material
from .eyes import IrisMap, cornea_weight, iris_frames, iris_map
from .regions import eye_angles, smoothstep, value_noise
from .skin import SkinMaps, skin_maps


@dataclass(frozen=True)
class Appearance:
    """Everything render/ needs to colour a head; drawn here, only converted there."""

    vertex_color: np.ndarray
    """(V, 3) float32 linear albedo per rig vertex (parts without maps)."""
    vertex_cornea: np.ndarray
    """(V,) float32 0..1: how much of the sclera shell is clear cornea."""
    vertex_roughness: np.ndarray
    """(V,) float32 principled roughness per vertex (parts without maps)."""
    skin: SkinMaps | None
    """UV-space skin maps, or None (skin coloured per vertex)."""
    iris: IrisMap | None = None
    """UV-space iris texture (``eyes.iris_map``), or None (iris coloured per vertex)."""


def _eye_colors(rest: np.ndarray, rig: FaceRig, mat: Material, rng: np.random.Generator
                ) -> tuple[np.ndarray, np.ndarray]:
    """((V, 3) eye albedo for sclera/iris vertices, (V,) cornea weight)."""
    theta, phi, iris_r = eye_angles(rest, rig)
    rel = theta / iris_r  # 0 at the pupil centre, 1 at the limbus
    fibres = 0.5 + 0.5 * portable.sin(23 * phi + 4 * rng.uniform() + 3 * portable.sin(7 * phi))
    iris_col = np.asarray(mat.iris_color)[None, :] * (
        1 + mat.iris_variation * (fibres[:, None] - 0.5) + 0.6 * mat.iris_variation * (0.6 - rel)[:, None])
    iris_col *= (1 - 0.6 * smoothstep(0.8, 1.0, rel))[:, None]  # limbal ring
    pupil = smoothstep(mat.pupil_fraction + 0.05, mat.pupil_fraction - 0.05, rel)
    veins = mat.sclera_veins * smoothstep(1.6, 3.2, rel) * np.abs(portable.cos(phi))
    sclera_col = np.asarray(mat.sclera_color) * (1 - 0.15 * smoothstep(1.5, 3.0, rel))[:, None]
    sclera_col = sclera_col * (1 - veins[:, None] * np.array([0.0, 0.35, 0.35]))
    iris_mask = rel < 1.05
    eye = np.where(iris_mask[:, None], iris_col * (1 - pupil[:, None]) + 0.005 * pupil[:, None], sclera_col)
    color = np.zeros((len(rest), 3))
    color[rig.vertex_parts == PART_ID["iris"]] = eye[rig.vertex_parts == PART_ID["iris"]]
    color[rig.vertex_parts == PART_ID["sclera"]] = sclera_col[rig.vertex_parts == PART_ID["sclera"]]
    frames = iris_frames(rest, rig)
    cornea = np.where(rig.vertex_parts == PART_ID["sclera"], cornea_weight(rest, frames) if frames else 0.0, 0.0)
    return color, cornea


def head_appearance(rig: FaceRig, rest: np.ndarray, mat: Material, rng: np.random.Generator,
                    skin_texels: int | None = None, hair: HairStyle | None = None) -> Appearance:
    """The appearance of ``rig`` with rest vertices ``rest`` (V, 3) metres under material ``mat``.
    skin_texels: texels per UV tile of the skin maps (default ``skin.SKIN_TEXELS``; 0: per-vertex skin);
    hair: the style painted into the skin maps under its strands (``hair_paint``)."""
    parts = rig.vertex_parts
    rest = np.asarray(rest, np.float32)
    color, cornea = _eye_colors(rest, rig, mat, rng)
    skin_like = np.isin(parts, [PART_ID["skin"], PART_ID["lips"], PART_ID["other"]])
    color[skin_like] = np.asarray(mat.skin_tone) * (1 + mat.mottling * value_noise(rest[skin_like], rng, 0.03))[:, None]
    color[parts == PART_ID["lips"]] = mat.lip_tint
    color[parts == PART_ID["pupil"]] = 0.005
    flat = {"teeth": mat.teeth_color, "gums_tongue": mat.gums_color, "mouth_interior": mat.mouth_color,
            "eyelashes": mat.eyelash_color, "eye_overlay": (0.0, 0.0, 0.0)}
    for part, col in flat.items():
        color[parts == PART_ID[part]] = col
    rough = np.where(parts == PART_ID["lips"], 0.3, mat.skin_roughness)
    maps = None
    if skin_texels != 0:
        maps = skin_maps(rig, rest, mat, rng, hair=hair, **({} if skin_texels is None else {"texels": skin_texels}))
    iris = iris_map(rig, rest, mat, rng) if skin_texels != 0 else None
    return Appearance(np.clip(color, 0.0, 1.0).astype(np.float32), cornea.astype(np.float32),
                      np.clip(rough, 0.05, 1.0).astype(np.float32), maps, iris)
