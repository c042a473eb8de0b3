"""The recipe schema: one pydantic model per YAML section, a docstring per field, unknown keys are errors.

A recipe maps 1:1 onto ``Recipe``. Values marked *Distribution* take a plain value or a tagged
distribution (see ``augment.sampling.distributions``) and are drawn once per sequence from that
sequence's own generator.
"""

from __future__ import annotations

import re
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..errors import quoted
from ..sampling.distributions import Distribution, as_distribution
from ..scene.randomize import SceneRanges
from ..sampling.head_pose import DEFAULT_ROTATION_STD_DEG, DEFAULT_TIMESCALE_S, DEFAULT_TRANSLATION_STD_M

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
MAX_SEQUENCES = 1_000_000
"""Sequences in one dataset: folders are seq_000000 to seq_999999 (six digits, so that they sort in order)."""


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


def _dist(value: object) -> object:
    return as_distribution(value)


def _check_range(name: str, dist: object, low: float, high: float) -> None:
    lo, hi = dist.bounds()  # type: ignore[attr-defined]
    if lo != lo or hi != hi:  # NaN: non-numeric values
        raise ValueError(f"{name} must be numeric")
    if lo < low or hi > high:
        raise ValueError(f"{name} must lie in [{low}, {high}], its distribution spans [{lo}, {hi}]")


class IdentitySpec(_Section):
    """How each sequence's face identity is drawn."""

    source: Literal["prior", "gaussian"] = "prior"
    """prior: identity weights from the rig's N(0, I) prior, encoded by the identity encoder;
    gaussian: z_id drawn from the Gaussian fitted to identity codes in the checkpoint."""
    temperature: float = Field(1.0, ge=0.0, le=3.0)
    """Scale of the standard deviation (0 = the mean face, 1 = the prior)."""


class ExpressionHoldSpec(_Section):
    """A smile held over a sequence's motion (``augment.sampling.expression_hold``)."""

    probability: float = Field(0.0, ge=0.0, le=1.0)
    """Share of sequences that hold a smile on top of their motion (0: none). At 0.7 it brought
    recipes/sim2real.yaml's smile statistics to the real photographs' but not its real-photo error down
    (BENCHMARKS.md, sim2real), so it is off unless a recipe asks."""
    amplitude: tuple[float, float] = (0.3, 1.0)
    """Range of the smile's mouthSmile weight, uniform (cheekSquint and eyeSquint follow it)."""
    open_share: float = Field(0.4, ge=0.0, le=1.0)
    """Share of the smiles with parted lips over the teeth (jawOpen, mouthUpperUp, mouthLowerDown)."""
    asymmetry: float = Field(0.2, ge=0.0, le=1.0)
    """The right side's weights are scaled by 1 + d, d uniform in [-asymmetry, asymmetry]."""

    @model_validator(mode="after")
    def _ordered(self) -> "ExpressionHoldSpec":
        low, high = self.amplitude
        if not 0.0 <= low <= high <= 1.0:
            raise ValueError(f"amplitude: expected 0 <= low <= high <= 1, got {[low, high]}")
        return self


class PerformanceSpec(_Section):
    """How each sequence's motion is made."""

    source: Distribution = Field(default="sample")  # type: ignore[assignment]
    """*Distribution* over ``sample`` (z_perf from the checkpoint's Gaussian), ``take`` (a window of a
    real take, retargeted onto the sequence's identity), ``interpolate`` (codes of two take
    windows blended with a random α) or ``keyframes`` (a take window seen only at every
    ``keyframe_every``-th frame; codes found by projection, the model in-betweens)."""
    temperature: float = Field(1.0, ge=0.0, le=3.0)
    """Scale of the z_perf Gaussian's standard deviation for ``sample``."""
    takes: list[str] = Field(default_factory=list)
    """Live Link CSVs or performance .npz files (globs allowed) for ``take``, ``interpolate``, ``keyframes``."""
    keyframe_every: int = Field(10, ge=2, le=240)
    """``keyframes``: spacing of the observed key-frames (the last frame is always a key)."""
    projection_steps: int = Field(150, ge=1, le=5000)
    """``keyframes``: optimiser steps of the projection."""
    chain_overlap_s: float = Field(1.0, ge=0.0, le=10.0)
    """Sequences longer than the motion model's training window are decoded as overlapping windows
    of that length, each from its own code, cross-faded over this many seconds (at most a third of
    the window; see ``augment.motion.apps.chain``). Shorter sequences are one window."""
    blinks: bool = True
    """Give generated motion (``sample``, ``interpolate``, ``keyframes``, chained segments) real blinks:
    a renewal process of the real takes' inter-blink intervals with their blink shapes
    (``augment.sampling.blinks``), applied along the rig's eyeBlink_L/R shapes in place of the
    model's own eyelid blinks (``augment.run.blink_layer``). ``take`` keeps the model's reconstruction.
    The rig must have eyeBlink_L and eyeBlink_R shapes."""
    bounded: bool = True
    """Fit each decoded frame of generated motion to the rig's expression weights bounded to [0, 1]
    (a box QP in the metric of the rig's shapes plus a weight-space ridge, ``augment.run.weight_layer``)
    and move the mesh to them, keeping what the decode holds outside the expression space. ``take`` is kept as decoded."""
    dynamics: bool = True
    """Bring each expression channel of generated motion to the real takes' dynamics before the bound:
    its frequency bands (differences of Gaussians of 0.025-0.4 s, and the slow drift) are scaled to the
    real per-band RMS, per channel and sequence (``augment.sampling.dynamics``,
    ``assets/motion_dynamics.json``); the eyelids are left to ``blinks``."""

    eye_rotation: bool = True
    """Turn the eyeballs by each frame's eyeLook weights (yaw 0.60 rad per unit of out − in, pitch 0.53
    rad per unit of up − down: Live Link's own eye tracking) on rigs whose eyeLook shapes move only the
    lids (ICT; ``augment.rig.eye_rotation``), every source; the gaze and iris labels follow. Rigs whose
    shapes turn the eyes (the built-in head) are left as they are."""
    expression_hold: ExpressionHoldSpec = Field(default_factory=ExpressionHoldSpec)
    """A smile that some sequences hold on top of their motion, every source and decoder alike: its
    probability and ranges (``ExpressionHoldSpec``). Held weights are bounded to [0, 1] with the motion's,
    also on ``take``."""

    _validate_source = field_validator("source", mode="before")(_dist)

    @model_validator(mode="after")
    def _sources(self) -> "PerformanceSpec":
        values = self.source.outcomes()
        if values is None:
            raise ValueError("source must be a constant or a choice of sample, take, interpolate or keyframes")
        bad = [v for v in values if v not in ("sample", "take", "interpolate", "keyframes")]
        if bad:
            raise ValueError(f"source values must be sample, take, interpolate or keyframes; got {quoted(bad)}")
        if any(v in ("take", "interpolate", "keyframes") for v in values) and not self.takes:
            raise ValueError("source 'take'/'interpolate'/'keyframes' needs performance.takes (CSV or .npz files)")
        return self


class TimingSpec(_Section):
    """Sequence length and frame rate."""

    duration_s: Distribution = Field(default={"dist": "uniform", "low": 1.0, "high": 2.0})  # type: ignore[assignment]
    """*Distribution* of the sequence duration in seconds (0.1 to 120)."""
    fps: Distribution = Field(default=30)  # type: ignore[assignment]
    """*Distribution* of the frame rate in frames per second (1 to 240)."""

    _validate = field_validator("duration_s", "fps", mode="before")(_dist)

    @model_validator(mode="after")
    def _ranges(self) -> "TimingSpec":
        _check_range("timing.duration_s", self.duration_s, 0.1, 120.0)
        _check_range("timing.fps", self.fps, 1.0, 240.0)
        return self


class HeadPoseSpec(_Section):
    """Rigid head motion: a smooth random process (see ``sampling.head_pose.HeadPoseProcess``)."""

    rotation_std_deg: tuple[float, float, float] = DEFAULT_ROTATION_STD_DEG
    """Standard deviation of yaw, pitch, roll in degrees (each 0 to 90)."""
    translation_std_m: tuple[float, float, float] = DEFAULT_TRANSLATION_STD_M
    """Standard deviation of the head translation in metres (each 0 to 0.2)."""
    timescale_s: float = Field(DEFAULT_TIMESCALE_S, gt=0.01, le=60.0)
    """Correlation time of the motion in seconds (larger is slower)."""

    @model_validator(mode="after")
    def _ranges(self) -> "HeadPoseSpec":
        if not all(0 <= v <= 90 for v in self.rotation_std_deg):
            raise ValueError(f"rotation_std_deg values must be in [0, 90], got {self.rotation_std_deg}")
        if not all(0 <= v <= 0.2 for v in self.translation_std_m):
            raise ValueError(f"translation_std_m values must be in [0, 0.2], got {self.translation_std_m}")
        return self


class SceneSpec(_Section):
    """Scene template and its per-sequence randomisation (``augment.scene.randomize``)."""

    template: Distribution = Field(default="studio")  # type: ignore[assignment]
    """*Distribution* over scene templates: names in ``scenes/`` (studio, office, outdoor, overcast,
    night, hdri) or paths to template YAML files."""
    randomize: bool = True
    """Sample camera, lights, materials and background around the template (False: the template as is)."""
    ranges: SceneRanges = Field(default_factory=SceneRanges)
    """How far sampled scenes stray from the template (``augment.scene.randomize.SceneRanges``, each
    field documented there): yaw_deg, pitch_deg, distance_scale, fov_scale, principal_jitter_px,
    target_jitter_m, ev_jitter, kelvin, light_orbit_deg, env_rotation, exposure_jitter, metering,
    photo_background, photo_fov_deg, photo_level, accessories (glasses, headwear, face_mask, occluder
    probabilities and their ranges: ``augment.scene.assets.accessories``), body (a neck, shoulders and torso in a
    garment: ``scene.assets.garments.BodyRanges``), hair (``scene.assets.hair_style.HairRanges``); unset fields
    keep its defaults."""
    hdri: list[str] = Field(default_factory=list)
    """HDR environment maps (.hdr/.exr paths, globs, or names in $AUGMENT_HDRI_DIR) that replace the
    template's envmap, one drawn per sequence; empty keeps the template's."""
    shutter: Distribution = Field(default=0.0)  # type: ignore[assignment]
    """*Distribution* of the open-shutter fraction of the frame interval for motion blur (0 to 1)."""

    _validate = field_validator("template", "shutter", mode="before")(_dist)

    @model_validator(mode="after")
    def _shutter(self) -> "SceneSpec":
        _check_range("scene.shutter", self.shutter, 0.0, 1.0)
        return self


class RenderSpec(_Section):
    """Image size and quality."""

    width: int = Field(256, ge=16, le=4096)
    """Image width in pixels."""
    height: int = Field(256, ge=16, le=4096)
    """Image height in pixels."""
    spp: int = Field(16, ge=1, le=4096)
    """Path-tracing samples per pixel for RGB (labels are exact pixel-centre ray casts)."""
    sampler: Literal["multijitter", "independent"] | None = None
    """Pixel sample pattern: multijitter (stratified, ~0.6x the noise of independent at equal spp and
    time; benchmarks/render/render_sampler.py) or independent. Unset: the scene template decides (multijitter)."""
    denoise: bool | None = None
    """Denoise RGB with OIDN (the optional ``pyoidn`` package, installed by scripts/install.sh); labels
    are never denoised. Unset: the scene template decides (the shipped templates denoise)."""
    skin_texels: int | None = Field(None, ge=64, le=4096)
    """Texels per UV tile side of the skin maps (albedo, roughness, pores). Unset: from the image size,
    3 per pixel of the larger side from 256 to 1,024 (``scene.assets.skin.texels_for``; 512 at 160 px);
    set it higher for close-ups where the face fills the frame."""


class OutputSpec(_Section):
    """What each sequence folder holds."""

    images: list[Literal["png", "exr"]] = Field(default_factory=lambda: ["png"], min_length=1)
    """png: 8-bit sRGB RGB plus 16-bit depth (mm) and 8-bit segmentation; exr: one float EXR per frame
    with linear RGB, depth, normals and segmentation channels."""
    geometry: list[Literal["npz", "ply"]] = Field(default_factory=lambda: ["npz"])
    """npz: one (T, V, 3) vertex array with times, head pose and weights; ply: one mesh per frame."""
    labels: list[Literal["landmarks", "camera", "head_pose", "bbox", "codes"]] = Field(
        default_factory=lambda: ["landmarks", "camera", "head_pose", "bbox", "codes"])
    """Label groups written to labels.json / labels.npz."""
    dense_landmarks: int = Field(0, ge=0, le=4096)
    """Dense landmarks per frame and camera (0: none): that many fixed surface points spread evenly over
    the head's skin and lips, the same points on every identity and expression (docs/labels.md); written
    to labels.npz only (``dense_landmarks_*``), with the ``landmarks`` group. E.g. 320 or 700; each set
    begins with the smaller ones."""


class Recipe(_Section):
    """A dataset recipe."""

    name: str
    """Dataset name: the folder under the output directory (letters, digits, ``_ . -``)."""
    seed: int = Field(0, ge=0, le=2**63 - 1)
    """Root seed; sequence i uses generators derived from (seed, i) only."""
    sequences: int = Field(4, ge=1, le=MAX_SEQUENCES)
    """Number of sequences (1 to 1,000,000: sequence folders are numbered with six digits)."""
    rig: str = "builtin"
    """``builtin``, ``ict`` (the cached ICT import) or a native rig file (.npz)."""
    decoder: Literal["model", "rig"] = "model"
    """model: meshes decoded by the 4D motion model (the paper's network); rig: meshes evaluated
    straight from the rig with the takes' blend weights (``take``/``interpolate`` sources and
    ``prior`` identities only; no checkpoint needed)."""
    checkpoint: str | None = None
    """Motion model checkpoint folder; default: the one shipped for the rig."""
    identity: IdentitySpec = Field(default_factory=IdentitySpec)
    """Identity sampling."""
    performance: PerformanceSpec = Field(default_factory=PerformanceSpec)
    """Performance sampling."""
    timing: TimingSpec = Field(default_factory=TimingSpec)
    """Length and frame rate."""
    head_pose: HeadPoseSpec = Field(default_factory=HeadPoseSpec)
    """Rigid head motion."""
    scene: SceneSpec = Field(default_factory=SceneSpec)
    """Scene template and randomisation."""
    render: RenderSpec = Field(default_factory=RenderSpec)
    """Render settings."""
    output: OutputSpec = Field(default_factory=OutputSpec)
    """Output contents."""

    @model_validator(mode="after")
    def _decoder_sources(self) -> "Recipe":
        values = self.performance.source.outcomes() or []
        if "keyframes" in values and self.identity.source != "prior":
            raise ValueError("performance.source 'keyframes' needs identity.source 'prior' (the take is placed "
                             "on a rig identity before its key-frames are projected)")
        if self.decoder == "rig":
            if "sample" in values or "keyframes" in values:
                raise ValueError("decoder 'rig' cannot 'sample' or in-between 'keyframes' (that needs the motion "
                                 "model); use performance.source take or interpolate")
            if self.identity.source != "prior":
                raise ValueError("decoder 'rig' needs identity.source 'prior' (rig identity weights)")
            if self.checkpoint is not None:
                raise ValueError("decoder 'rig' uses no checkpoint; remove 'checkpoint'")
        return self

    @field_validator("sequences", mode="before")
    @classmethod
    def _sequence_count(cls, v: Any) -> Any:
        """Whole numbers written as 1e6 or 1000.0 are counts too; past MAX_SEQUENCES the message says why."""
        if isinstance(v, str):  # YAML 1.1 reads 1e12 (no dot) as a string
            try:
                v = float(v)
            except ValueError:
                return v  # pydantic's integer error
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        if isinstance(v, int) and not isinstance(v, bool) and v > MAX_SEQUENCES:
            raise ValueError(f"at most {MAX_SEQUENCES:,} sequences in one dataset, got {v:,} (sequence folders "
                             "are numbered with six digits); make a larger set as several datasets, each with "
                             "its own name and seed")
        return v

    @field_validator("name")
    @classmethod
    def _safe_name(cls, v: str) -> str:
        if not _NAME.match(v) or v in (".", ".."):
            raise ValueError("must be 1-64 letters, digits, '_', '.' or '-', starting with a letter or digit")
        return v
