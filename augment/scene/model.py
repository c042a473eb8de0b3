"""Scene description: cameras, lights, materials and background as frozen dataclasses (no mitsuba here).

Frames
------
World frame = rig frame (metres, +y up, +z out of the face) translated so that the centroid of the
rig's 68 canonical landmarks (the face centre) is the origin. Head pose is a rigid transform about
that origin, applied per frame. Cameras use the OpenCV convention in every label (x right, y down,
z forward); Mitsuba's own camera frame (x left, y up, z forward) never leaves render/mitsuba.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated

from pydantic import ConfigDict, InstanceOf, Strict, StrictBool, StrictInt, StrictStr

from .. import portable
from ..errors import InputError
from .attached import AttachedMesh

Real = Annotated[float, Strict()]
"""A number in a template file: an int or a float (stored as float), never a bool or a string."""
Vec3 = tuple[Real, Real, Real]
RGB = tuple[Real, Real, Real]
_FILE = ConfigDict(extra="forbid")
"""How ``scene.templates`` validates these dataclasses from YAML: unknown keys are errors."""

LIGHT_KINDS = ("envmap", "sunsky", "area", "point", "spot", "constant")
SAMPLERS = ("multijitter", "independent")
BACKGROUND_KINDS = ("color", "gradient", "noise", "image", "env", "photo")
HAIR_FAMILIES = ("none", "buzz", "short", "medium", "long", "curly", "coily", "tied")
FACIAL_HAIR = ("none", "stubble", "moustache", "beard")


def pattern_spp(sampler: str, spp: int) -> int:
    """Samples per pixel a sampler actually takes for a requested ``spp``: multijitter lays samples
    on an a × b grid with a = floor(sqrt(spp)), b = ceil(spp / a) (Mitsuba's rule, checked for 1-299),
    so 32 becomes 35; independent takes any count."""
    if sampler != "multijitter":
        return spp
    a = math.isqrt(spp)
    return a * -(-spp // a)


@dataclass(frozen=True)
class Camera:
    """A calibrated pinhole camera looking at the face."""

    __pydantic_config__ = _FILE

    position: Vec3 = (0.0, 0.0, 0.6)
    """Centre of projection in world metres."""
    target: Vec3 = (0.0, 0.0, 0.0)
    """World point the optical axis passes through."""
    up: Vec3 = (0.0, 1.0, 0.0)
    """Approximate world up direction of the image (image rows run against it)."""
    fov_deg: Real = 24.0
    """Horizontal field of view in degrees (sets fx = W / 2 / tan(fov / 2); square pixels)."""
    width: StrictInt = 256
    """Image width in pixels."""
    height: StrictInt = 256
    """Image height in pixels."""
    principal_offset: tuple[Real, Real] = (0.0, 0.0)
    """Principal point minus the image centre, in pixels (x right, y down)."""
    name: StrictStr = "cam0"
    """Name used in output file names and label keys."""

    def __post_init__(self) -> None:
        if not (1.0 <= self.fov_deg <= 150.0):
            raise InputError(f"camera {self.name!r}: fov_deg must be in [1, 150], got {self.fov_deg}")
        if not (8 <= self.width <= 8192 and 8 <= self.height <= 8192):
            raise InputError(f"camera {self.name!r}: width/height must be in [8, 8192], got {self.width}x{self.height}")
        d = [p - t for p, t in zip(self.position, self.target)]
        if math.sqrt(sum(x * x for x in d)) < 1e-6:
            raise InputError(f"camera {self.name!r}: position equals target")

    @staticmethod
    def orbit(distance: float, yaw_deg: float = 0.0, pitch_deg: float = 0.0, target: Vec3 = (0.0, 0.0, 0.0),
              **kw: object) -> "Camera":
        """A camera ``distance`` metres from ``target``; yaw turns about +y (positive: towards the
        subject's left, +x), pitch raises it (positive: looking down at the face)."""
        yaw, pitch = math.radians(yaw_deg), math.radians(pitch_deg)
        cy, sy, cp, sp = (float(f(a)) for f, a in ((portable.cos, yaw), (portable.sin, yaw),
                                                     (portable.cos, pitch), (portable.sin, pitch)))
        offset = (distance * cp * sy, distance * sp, distance * cp * cy)
        pos = tuple(t + o for t, o in zip(target, offset))
        return Camera(position=pos, target=tuple(target), **kw)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Light:
    """One light. ``kind`` selects which fields matter (see ``LIGHT_KINDS``)."""

    __pydantic_config__ = _FILE

    kind: StrictStr
    """envmap (HDR file), sunsky (procedural sun and sky), area (rectangle), point, spot, constant (uniform sky)."""
    ev: Real = 0.0
    """Intensity in exposure values: radiance/intensity is multiplied by 2**ev."""
    kelvin: Real = 6500.0
    """Colour temperature (2,700–7,500 K typical) for area/point/spot/constant; ignored when ``color`` is set."""
    color: RGB | None = None
    """Explicit linear RGB tint instead of ``kelvin``."""
    position: Vec3 = (0.0, 0.5, 1.0)
    """World position of area/point/spot lights (metres)."""
    target: Vec3 = (0.0, 0.0, 0.0)
    """Where area and spot lights point."""
    size: Real = 0.5
    """Side length of an area light's square (metres)."""
    filename: StrictStr = ""
    """Envmap: path of an equirectangular .hdr/.exr; a bare name is looked up in $AUGMENT_HDRI_DIR or ../shared/hdri."""
    rotation_deg: Real = 0.0
    """Envmap/sunsky: rotation about world +y in degrees."""
    sun_elevation_deg: Real = 45.0
    """Sunsky: sun elevation above the horizon."""
    sun_azimuth_deg: Real = 30.0
    """Sunsky: sun azimuth about +y, 0 = in front of the face (+z), positive towards +x."""
    turbidity: Real = 3.0
    """Sunsky: atmospheric turbidity (1–10)."""
    cutoff_deg: Real = 30.0
    """Spot: half-angle of the cone."""

    def __post_init__(self) -> None:
        if self.kind not in LIGHT_KINDS:
            raise InputError(f"light kind {self.kind!r}: expected one of {LIGHT_KINDS}")
        if self.kind == "envmap" and not self.filename:
            raise InputError("light kind 'envmap' needs a filename")
        if not (1000.0 <= self.kelvin <= 40000.0):
            raise InputError(f"light kelvin must be in [1000, 40000], got {self.kelvin}")
        if self.size <= 0:
            raise InputError(f"light size must be > 0, got {self.size}")
        if not (1.0 <= self.turbidity <= 10.0):
            raise InputError(f"light turbidity must be in [1, 10], got {self.turbidity}")


@dataclass(frozen=True)
class Material:
    """Appearance of the whole head; linear-RGB albedos, regional variation made per vertex."""

    __pydantic_config__ = _FILE

    skin_tone: RGB = (0.55, 0.36, 0.27)
    """Base skin albedo (linear RGB)."""
    skin_roughness: Real = 0.45
    """Principled roughness of skin."""
    skin_specular: Real = 0.35
    """Principled specular (F0 scale) of skin."""
    lip_tint: RGB = (0.42, 0.16, 0.15)
    """Albedo of the red of the lips (blended in inside the outer lip contour)."""
    cheek_tint: RGB = (0.60, 0.30, 0.26)
    """Albedo the cheeks are pulled towards."""
    cheek_strength: Real = 0.25
    """Blend weight of ``cheek_tint`` at the cheek centres (0–1)."""
    mottling: Real = 0.06
    """Relative amplitude of low-frequency albedo noise on skin."""
    brow_color: RGB = (0.05, 0.035, 0.025)
    """Albedo of the eyebrows, painted on the skin along the brow landmarks (17–26)."""
    brow_density: Real = 0.8
    """Eyebrow opacity at the brow centre line (0 = no brows)."""
    sclera_color: RGB = (0.72, 0.68, 0.64)
    """Albedo of the white of the eye."""
    iris_color: RGB = (0.18, 0.11, 0.05)
    """Mean iris albedo."""
    iris_variation: Real = 0.35
    """Radial/angular variation of the iris albedo (0–1)."""
    pupil_fraction: Real = 0.42
    """Pupil radius as a fraction of the iris radius."""
    eye_roughness: Real = 0.03
    """Roughness of the wet eye surface (small: sharp cornea highlight)."""
    teeth_color: RGB = (0.62, 0.58, 0.50)
    """Albedo of the teeth."""
    gums_color: RGB = (0.45, 0.12, 0.12)
    """Albedo of gums and tongue."""
    mouth_color: RGB = (0.10, 0.025, 0.025)
    """Albedo of the mouth interior (dark)."""
    eyelash_color: RGB = (0.02, 0.015, 0.012)
    """Albedo of the eyelashes."""
    freckles: Real = 0.0
    """Freckle density on the nose and cheeks (0 = none, 1 = dense), painted into the skin maps."""
    moles: Real = 1.0
    """Mean number of moles on the skin (Poisson)."""
    oiliness: Real = 0.4
    """How much shinier (lower roughness) the T-zone (forehead, nose) is than the rest (0–1)."""
    pore_depth: Real = 0.4
    """Strength of the pore bump map (0 = smooth skin)."""
    sclera_veins: Real = 0.3
    """Redness of the sclera's veins towards the eye corners (0–1)."""
    iris_collarette: RGB = (0.11, 0.06, 0.025)
    """Albedo of the iris's pupillary zone (inside the collarette); ``iris_color`` is the outer zone's."""

    def __post_init__(self) -> None:
        for name in ("skin_tone", "lip_tint", "cheek_tint", "brow_color", "sclera_color", "iris_color", "teeth_color",
                     "gums_color", "mouth_color", "eyelash_color", "iris_collarette"):
            value = getattr(self, name)
            if len(value) != 3 or not all(0.0 <= c <= 1.0 for c in value):
                raise InputError(f"material {name} must be 3 values in [0, 1], got {value}")
        for name in ("skin_roughness", "skin_specular", "cheek_strength", "brow_density", "mottling", "iris_variation",
                     "pupil_fraction", "eye_roughness", "freckles", "oiliness", "pore_depth", "sclera_veins"):
            if not (0.0 <= getattr(self, name) <= 1.0):
                raise InputError(f"material {name} must be in [0, 1], got {getattr(self, name)}")
        if not (0.0 <= self.moles <= 50.0):
            raise InputError(f"material moles must be in [0, 50], got {self.moles}")


@dataclass(frozen=True)
class Background:
    """What is seen where no geometry is hit (composited behind the path-traced alpha)."""

    __pydantic_config__ = _FILE

    kind: StrictStr = "color"
    """color, gradient (top→bottom), noise (smooth procedural), image (file), env (the visible environment
    map), photo (a pinhole crop of the equirectangular panorama ``image``)."""
    color: RGB = (0.18, 0.18, 0.18)
    """Colour, gradient top colour, or noise mean (linear RGB)."""
    color2: RGB = (0.05, 0.05, 0.05)
    """Gradient bottom colour, or noise second colour."""
    image: StrictStr = ""
    """Image file for kind=image (any format OpenImageIO reads; 8-bit files are taken as sRGB)."""
    noise_scale: Real = 8.0
    """Number of noise cells across the image for kind=noise."""
    noise_seed: StrictInt = 0
    """kind=noise: seed of the pattern (sampled scenes take the drawn scene seed), so the backdrop is
    plain data and the renderer draws nothing."""
    photo_yaw_deg: Real = 0.0
    """kind=photo: view direction into the panorama ``image``, degrees about +y (0 = its centre column)."""
    photo_pitch_deg: Real = 0.0
    """kind=photo: view elevation in degrees (positive looks up)."""
    photo_fov_deg: Real = 60.0
    """kind=photo: horizontal field of view of the crop in degrees."""
    photo_level: Real = 0.18
    """kind=photo: the crop is scaled to this mean linear luminance (before the camera exposure)."""
    photo_blur: Real = 0.0
    """kind=photo: defocus of the backdrop, 0 (sharp) to 1 (a Gaussian of 1.2 % of the image width)."""

    def __post_init__(self) -> None:
        if self.kind not in BACKGROUND_KINDS:
            raise InputError(f"background kind {self.kind!r}: expected one of {BACKGROUND_KINDS}")
        if self.kind in ("image", "photo") and not self.image:
            raise InputError(f"background kind {self.kind!r} needs an image path")
        if not (1.0 <= self.photo_fov_deg <= 150.0):
            raise InputError(f"background photo_fov_deg must be in [1, 150], got {self.photo_fov_deg}")
        if self.photo_level <= 0 or not (0.0 <= self.photo_blur <= 1.0):
            raise InputError(f"background photo_level must be > 0 and photo_blur in [0, 1], got "
                             f"{self.photo_level}, {self.photo_blur}")


@dataclass(frozen=True)
class HairStyle:
    """One head's hair as parameters; ``scene.assets.hair.grow_hair`` turns it into strands on the rig."""

    __pydantic_config__ = _FILE

    family: StrictStr = "short"
    """Scalp style: none, buzz, short, medium, long, curly, coily or tied (pulled back to a bun)."""
    length_m: Real = 0.05
    """Scalp strand length (metres) before curl."""
    coverage: Real = 3.0
    """Mean number of strand layers over the scalp: strands = coverage x scalp area / (length x width),
    capped (``scene.assets.hair.MAX_SCALP_STRANDS``; past the cap strands get thicker instead)."""
    radius_m: Real = 0.00008
    """Strand radius at the root (metres; tapers to a third at the tip). Thicker than a real hair
    (~0.04 mm) because each rendered strand stands for several."""
    curl_radius_m: Real = 0.0
    """Radius of the helical curl of each strand (0: straight)."""
    curl_period_m: Real = 0.02
    """Length along the strand of one curl turn."""
    clumping: Real = 0.3
    """How far strand tips are pulled onto their clump's guide strand (0-1)."""
    parting: Real = 0.3
    """Side of the parting line as a fraction of the head's half-width (-1 right .. 1 left; 0 centre)."""
    fringe: Real = 0.0
    """How much of the front hair falls forward over the forehead (0: combed back, 1: a fringe)."""
    eumelanin: Real = 1.3
    """Eumelanin concentration of the hair fibre (Mitsuba ``hair`` BSDF; ~0.3 blond, 1.3 brown, 8 black)."""
    pheomelanin: Real = 0.2
    """Pheomelanin concentration (red); auburn and ginger hair have more of it."""
    grey_fraction: Real = 0.0
    """Fraction of unpigmented (grey/white) strands; grows with age."""
    brow_strands: StrictInt = 350
    """Strands per eyebrow (0: no brow geometry; the painted brow stays in the skin maps)."""
    facial: StrictStr = "none"
    """Facial hair: none, stubble, moustache or beard."""
    facial_length_m: Real = 0.003
    """Facial hair strand length (metres)."""
    seed: StrictInt = 0
    """Seed of the strand placement (roots, directions, curl phases)."""

    def __post_init__(self) -> None:
        if self.family not in HAIR_FAMILIES:
            raise InputError(f"hair family {self.family!r}: expected one of {HAIR_FAMILIES}")
        if self.facial not in FACIAL_HAIR:
            raise InputError(f"hair facial {self.facial!r}: expected one of {FACIAL_HAIR}")
        for name, low, high in (("length_m", 0.0, 0.6), ("coverage", 0.0, 20.0), ("radius_m", 1e-6, 0.002),
                                ("curl_radius_m", 0.0, 0.05),
                                ("curl_period_m", 0.001, 0.2), ("clumping", 0.0, 1.0), ("parting", -1.0, 1.0),
                                ("fringe", 0.0, 1.0), ("eumelanin", 0.0, 12.0), ("pheomelanin", 0.0, 12.0),
                                ("grey_fraction", 0.0, 1.0), ("facial_length_m", 0.0, 0.2)):
            if not (low <= getattr(self, name) <= high):
                raise InputError(f"hair {name} must be in [{low}, {high}], got {getattr(self, name)}")
        if not (0 <= self.brow_strands <= 5000):
            raise InputError(f"hair brow_strands must be in [0, 5000], got {self.brow_strands}")


@dataclass(frozen=True)
class Scene:
    """Everything the renderer needs besides the per-frame vertices and head pose."""

    __pydantic_config__ = _FILE

    cameras: tuple[Camera, ...] = (Camera(),)
    """One or more calibrated cameras; every view of a frame is rendered and labelled."""
    lights: tuple[Light, ...] = (Light(kind="constant"),)
    """Lights; at least one."""
    material: Material = field(default_factory=Material)
    """Head appearance."""
    background: Background = field(default_factory=Background)
    """Background behind the head."""
    spp: StrictInt = 16
    """Path-tracing samples per pixel for RGB (labels always use exact pixel-centre ray casts)."""
    sampler: StrictStr = "multijitter"
    """Pixel sample pattern of the path tracer: multijitter (stratified; less noise at equal spp,
    see benchmarks/render/render_sampler.py) or independent (uniform random)."""
    max_depth: StrictInt = 6
    """Path length limit of the path tracer."""
    seed: StrictInt = 0
    """Sampler seed of the path tracer (the frame index is added), so renders are reproducible."""
    shutter: Real = 0.0
    """Motion blur: open-shutter fraction of the frame interval (0 = none); sub-frames interpolate vertices."""
    blur_steps: StrictInt = 4
    """Number of sub-frames averaged when ``shutter`` > 0 (spp is split between them)."""
    exposure_ev: Real = 0.0
    """Camera exposure: linear RGB is multiplied by 2**exposure_ev before writing (after metering)."""
    metering: StrictStr = "fixed"
    """fixed: the exposure is ``exposure_ev`` alone. face: each camera first meters the light on the
    face's skin on its first frame with a face and holds it for the sequence (face-priority
    auto-exposure, ``render.exposure``); ``exposure_ev`` is then an offset from it."""
    white_balance: Real = 0.7
    """Camera white balance: 0 keeps the lights' colour cast, 1 fully neutralises the mean light colour."""
    denoise: StrictBool = False
    """Denoise RGB (never labels) with OIDN when the optional ``pyoidn`` package is installed."""
    environment_xml: StrictStr = ""
    """Optional Mitsuba 3 XML scene whose shapes and emitters surround the head (its sensors and
    integrator are ignored); labels treat its geometry as background that can hide landmarks."""
    name: StrictStr = "scene"
    """Template name."""
    attachments: tuple[InstanceOf[AttachedMesh], ...] = ()
    """Meshes that go with the head (glasses, headwear, masks, props; ``scene.attached``), drawn per
    sequence from the rest face (``scene.assets.accessories``), never written in a template."""
    hair: HairStyle | None = None
    """Hair strands on the head (scalp, brows, facial hair), or None (bald; brows only painted)."""

    def __post_init__(self) -> None:
        if not self.cameras:
            raise InputError("scene needs at least one camera")
        if not self.lights:
            raise InputError("scene needs at least one light")
        envs = [lt.kind for lt in self.lights if lt.kind in ("envmap", "sunsky", "constant")]
        if len(envs) > 1:
            raise InputError(f"scene lights: at most one of envmap/sunsky/constant (Mitsuba allows one environment), got {envs}")
        if len({c.name for c in self.cameras}) != len(self.cameras):
            raise InputError(f"scene camera names must be unique, got {[c.name for c in self.cameras]}")
        if not (1 <= self.spp <= 65536):
            raise InputError(f"scene spp must be in [1, 65536], got {self.spp}")
        if self.sampler not in SAMPLERS:
            raise InputError(f"scene sampler must be one of {list(SAMPLERS)}, got {self.sampler!r}")
        if not (0.0 <= self.shutter <= 1.0):
            raise InputError(f"scene shutter must be in [0, 1], got {self.shutter}")
        if not (0.0 <= self.white_balance <= 1.0):
            raise InputError(f"scene white_balance must be in [0, 1], got {self.white_balance}")
        if self.blur_steps < 1:
            raise InputError(f"scene blur_steps must be >= 1, got {self.blur_steps}")
        if self.metering not in ("fixed", "face"):
            raise InputError(f"scene metering must be 'fixed' or 'face', got {self.metering!r}")
