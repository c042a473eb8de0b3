"""Options of ``augment animate sample|retarget|interpolate|extrapolate|retime|inpaint|denoise`` (see
``options`` for how a field is also its command-line argument). Shared flags come from the base
classes, in the order ``--help`` lists them."""

from __future__ import annotations

from .options import Options, arg, json_flag


@Options
class AnimateOptions:
    """What every animate command takes: checkpoint, rig, output and the seed."""

    out: str = arg("--out", required=True, help="output folder: one sub-folder per sequence plus animate.json")
    checkpoint: str = arg("--checkpoint", default="builtin",
                          help="'builtin' or 'ict' (shipped for that rig) or a run folder from augment train")
    rig: str = arg("--rig", default="builtin", help="the checkpoint's rig: 'builtin', 'ict' or a native .npz")
    fps: float = arg("--fps", type=float, default=30.0, help="frame rate of takes and outputs")
    seed: int = arg("--seed", type=int, default=0, help="seeds every random draw (codes, identities, noise)")
    mesh_format: str = arg("--mesh-format", choices=["ply", "obj", "none"], default="ply",
                           help="per-frame meshes to write")
    preview: str | None = arg("--preview", choices=["mp4", "gif"], help="also write a quick raster preview")
    plot_vertex: str | None = arg("--plot-vertex", metavar="INDEX|lower_lip",
                                  help="PNG of this vertex's trajectory, input vs output")
    json: bool = json_flag()


def _take(required: bool):
    return arg("--take", required=required, help="Live Link CSV or performance .npz")


def _mean_face():
    return arg("--mean-face", action="store_true", help="show takes on the mean face, not a --seed identity")


@Options
class TakeOptions(AnimateOptions):
    """A command on one window of one take."""

    take: str = _take(required=True)
    frames: str = arg("--frames", default="0:120", help="window start:stop of the take (stop exclusive)")
    mean_face: bool = _mean_face()


@Options
class ProjectOptions(TakeOptions):
    """A projection onto the model of a take (then ``--take``) or an observed sequence (``--input``)."""

    take: str | None = _take(required=False)
    input: str | None = arg("--input", help="instead of --take: NPZ with vertices (T, V, 3), NaN = missing")
    steps: int = arg("--steps", type=int, default=150, help="Adam steps of the projection")
    prior_weight: float = arg("--prior-weight", type=float, default=1e-4,
                              help="pull of the codes towards their Gaussians")
    time_shift: bool = arg("--time-shift", action="store_true", help="also fit a time offset")


@Options
class SampleOptions(AnimateOptions):
    """``augment animate sample``."""

    count: int = arg("--count", type=int, default=4, help="sequences to sample")
    seconds: float = arg("--seconds", type=float, default=4.0,
                         help="length of each sequence (any length: past the training window, in cross-faded "
                              "segments)")
    overlap: float = arg("--overlap", type=float, default=1.0,
                         help="cross-fade between segments, seconds (at most a third of the training window)")
    temperature: float = arg("--temperature", type=float, default=1.0,
                             help="spread of the z_perf Gaussian (0 = its mean)")
    identity: str = arg("--identity", choices=["prior", "gaussian"], default="prior",
                        help="identities from the rig prior (through the encoder) or the z_id Gaussian")


@Options
class RetargetOptions(TakeOptions):
    """``augment animate retarget``."""

    identities: int = arg("--identities", type=int, default=3, help="other prior identities to carry the take onto")


@Options
class InterpolateOptions(AnimateOptions):
    """``augment animate interpolate``."""

    take_a: str = arg("--take-a", required=True, help="first take (CSV or .npz)")
    take_b: str = arg("--take-b", required=True, help="second take (CSV or .npz)")
    frames_a: str = arg("--frames-a", default="0:120", help="window of the first take")
    frames_b: str = arg("--frames-b", default="0:90", help="window of the second take (lengths may differ)")
    alphas: str = arg("--alphas", default="0,0.25,0.5,0.75,1", help="comma-separated blend factors")
    seconds: float | None = arg("--seconds", type=float, help="output length (default: the longer window)")
    mean_face: bool = arg("--mean-face", action="store_true", help="the mean face instead of a --seed identity")


@Options
class ExtrapolateOptions(TakeOptions):
    """``augment animate extrapolate``."""

    factor: float = arg("--factor", type=float, default=4.0, help="output length as a multiple of the window")


@Options
class RetimeOptions(TakeOptions):
    """``augment animate retime``."""

    speed: float = arg("--speed", type=float, default=1.0, help="> 1 faster, < 1 slower")
    warp_power: float | None = arg("--warp-power", type=float, help="time warp u**P (P > 1 eases in)")


@Options
class InpaintOptions(ProjectOptions):
    """``augment animate inpaint``."""

    keyframes_every: int | None = arg("--keyframes-every", type=int, help="observe only every Nth frame")
    gap: list[str] | None = arg("--gap", action="append", metavar="START:LENGTH", help="missing frames (repeatable)")
    hide_part: list[str] | None = arg("--hide-part", action="append",
                                      help="missing vertex region, e.g. lips (repeatable)")
    blend_with: str | None = arg("--blend-with", help="second take stacked after --take, transition in between")
    blend_frames: str = arg("--blend-frames", default="0:60", help="window of --blend-with")
    transition: int = arg("--transition", type=int, default=20, help="free frames between the two blended takes")
    exact_keys: bool = arg("--exact-keys", action="store_true",
                           help="add the residual at observed frames, interpolated")


@Options
class DenoiseOptions(ProjectOptions):
    """``augment animate denoise``."""

    noise_mm: float = arg("--noise-mm", type=float, default=0.0, help="with --take: Gaussian vertex noise (mm per axis)")
    noise_weights: float = arg("--noise-weights", type=float, default=0.0,
                               help="with --take: Gaussian noise on blend weights")
