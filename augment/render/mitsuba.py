"""The only module that imports mitsuba/drjit: build a scene once per sequence, update it per frame,
render RGB by path tracing and the labels by exact pixel-centre ray casts.

Per frame only vertex positions/normals, camera poses and the environment rotation change, through
``mi.traverse`` → ``params.update()`` with opaque values, so the kernels compiled for frame 1 are
reused (``kernel_counts`` reports it). One Mitsuba mesh per rig part, each with its own BSDF;
``eye_overlay`` parts are left out (transparent shells, see render.labels).
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from .. import portable
from ..errors import AugmentError, InputError
from ..rig.model import PART_ID, PART_NAMES, FaceRig
from ..scene.assets.appearance import Appearance
from ..scene.assets.eyes import IrisMap
from ..scene.assets.hair import HairGroup, grow_hair
from ..scene.assets.hair_paint import painted_hair_class
from ..scene.assets.skin import SkinMaps
from ..scene.attached import AttachedMaterial, AttachedMesh, attached_world
from ..scene.model import Camera, Light, Scene, pattern_spp
from . import labels as L
from .arrays import (blend_pose, cast_through_lashes, finish_rgb, pixel_centre_rays, pixel_labels, point_labels,
                     point_targets, rotation_y, surface_normals)
from ..io.files import read_linear_rgb
from .backgrounds import background_image, env_mean_radiance, resolve_image
from .denoise import set_denoise_threads
from .exposure import face_meter_ev
from .landmarks_dense import dense_landmarks as dense_points
from .landmarks_eyes import cornea_normals, eye_rings
from .hair import bundle_rays, hair_coverage, posed_strands, ribbon_layout, ribbon_vertices
from .materials import LUMA as _LUMA, lash_mask, vertex_normals, white_balance_gains
from .parts import PartMesh, split_parts
from .visibility import OCCLUSION_EPS_M
from .variant import load_mitsuba
from .visibility import ATTACHED_CODES, OCCLUDER

mi, dr = load_mitsuba()
log = logging.getLogger(__name__)

SUNSKY_CALIBRATION = 1.85  # sunsky scale: a white surface facing a 40-degree sun reads ~1 at ev 0 (measured)
SUNLIGHT_TINT = np.array([1.05, 1.0, 0.92])  # daylight through a clear atmosphere, luminance ~1
BUMP_SCALE = 0.0015  # bumpmap scale at pore_depth 1 (height in [-1, 1] over a 1024-texel UV tile)
CORNEA = "iris_coat"
"""How the cornea is made. ``iris_coat``: the cornea disc of the eye shell is not rendered; the iris
carries the cornea's specular layer (F0 of n = 1.376) shaded with the corneal sphere's normals, so
it is lit directly and shows the catchlight. ``dielectric``: the disc stays as a refracting dielectric
in front of the iris (ICT; the built-in head's iris sits in front of its shell), which shadows the
iris from every light sample. benchmarks/render/cornea_compare.py renders both side by side."""
CORNEA_SPECULAR = 0.31  # principled specular: F0 = 0.08 * 0.31 = 0.025, a n = 1.376 interface
CORNEA_ROUGHNESS = 0.04


def _floats(a: np.ndarray) -> "mi.Float":
    """A flat float32 drjit array from numpy, always 64-byte aligned: drjit may wrap numpy memory, and the
    alignment it sees is part of the kernel, so unaligned inputs would compile a second kernel variant."""
    flat = np.ascontiguousarray(a, dtype=np.float32).ravel()
    buf = np.empty(flat.size + 16, np.float32)
    off = (-buf.ctypes.data % 64) // 4
    out = buf[off:off + flat.size]
    out[:] = flat
    return mi.Float(out)


def _mi_to_world(position, target, up) -> "mi.ScalarTransform4f":
    """Mitsuba look_at (camera x left, y up, z forward)."""
    return mi.ScalarTransform4f().look_at(origin=[float(x) for x in position], target=[float(x) for x in target],
                                          up=[float(x) for x in up])


def _opaque_transform(position, target, up) -> "mi.Transform4f":
    m = np.array(_mi_to_world(position, target, up).matrix, dtype=np.float64).reshape(4, 4)
    t = mi.Transform4f(mi.Matrix4f(m))
    dr.make_opaque(t)
    return t


def _opaque(value):
    """``value`` made opaque, so a per-frame change is a new input, not a new kernel."""
    dr.make_opaque(value)
    return value


def _map(data: np.ndarray, maps: SkinMaps | IrisMap, raw: bool) -> dict:
    """A bitmap texture of an (H, W[, C]) atlas array; ``to_uv`` maps the atlas's UV tiles onto [0, 1]^2."""
    img = np.ascontiguousarray(data if data.ndim == 3 else data[..., None], dtype=np.float32)
    to_uv = mi.ScalarTransform4f().scale([1.0 / maps.tiles[0], 1.0 / maps.tiles[1], 1.0]) @ \
        mi.ScalarTransform4f().translate([-maps.origin[0], -maps.origin[1], 0.0])
    return {"type": "bitmap", "bitmap": mi.Bitmap(img), "raw": raw, "filter_type": "bilinear",
            "wrap_mode": "clamp", "to_uv": to_uv}


def _skin_bsdf(part: str, scene: Scene, maps: SkinMaps | None) -> dict:
    """Principled skin: per-vertex colour and roughness, or the UV maps (with a pore bump) where given."""
    mat = scene.material
    if maps is None or part not in maps.parts:
        return {"type": "principled", "base_color": {"type": "mesh_attribute", "name": "vertex_color"},
                "roughness": {"type": "mesh_attribute", "name": "vertex_roughness"},
                "specular": mat.skin_specular, "sheen": 0.1}
    bsdf = {"type": "principled", "base_color": _map(maps.albedo, maps, raw=False),
            "roughness": _map(maps.roughness, maps, raw=True), "specular": mat.skin_specular, "sheen": 0.1}
    if maps.bump_scale <= 0:
        return bsdf
    return {"type": "bumpmap", "arbitrary": _map(maps.height, maps, raw=True), "scale": BUMP_SCALE * maps.bump_scale,
            "bsdf": bsdf}


def _bsdf(part: str, scene: Scene, rough_eye: float, maps: SkinMaps | None = None, iris: IrisMap | None = None
          ) -> dict:
    color = {"type": "mesh_attribute", "name": "vertex_color"}
    if part in ("skin", "lips", "other"):
        return _skin_bsdf(part, scene, maps)
    if part == "sclera":
        wet = {"type": "principled", "base_color": color, "roughness": rough_eye, "specular": 0.6}
        clear = {"type": "dielectric" if CORNEA == "dielectric" else "thindielectric", "int_ior": 1.376}
        return {"type": "blendbsdf", "weight": {"type": "mesh_attribute", "name": "vertex_cornea"},
                "bsdf_0": wet, "bsdf_1": clear}
    if part in ("iris", "pupil"):
        coat = CORNEA == "iris_coat"
        base = _map(iris.albedo, iris, raw=False) if part == "iris" and iris is not None else color
        return {"type": "principled", "base_color": base, "roughness": CORNEA_ROUGHNESS if coat else 0.5,
                "specular": CORNEA_SPECULAR if coat else 0.2}
    if part in ("teeth", "gums_tongue"):
        return {"type": "principled", "base_color": color, "roughness": 0.35, "specular": 0.5}
    if part == "eyelashes":
        mask = mi.Bitmap(np.ascontiguousarray(lash_mask()[::-1, :, None]))  # Mitsuba's row 0 is v = 0
        return {"type": "mask", "bsdf": {"type": "diffuse", "reflectance": color},
                "opacity": {"type": "bitmap", "bitmap": mask, "raw": True, "filter_type": "nearest", "wrap_mode": "repeat"}}
    return {"type": "diffuse", "reflectance": color}


def _attached_bsdf(mat: AttachedMaterial, texture: np.ndarray | None = None) -> dict:
    """An attached mesh's BSDF: principled (its colour, or the (H, W, 3) albedo ``texture`` over its UVs,
    row 0 at v = 0 as Mitsuba reads it), or a thin dielectric sheet tinted by ``color`` (lenses)."""
    if mat.kind == "thin_glass":
        return {"type": "thindielectric", "int_ior": mat.ior,
                "specular_transmittance": {"type": "rgb", "value": list(mat.color)}}
    base = {"type": "rgb", "value": list(mat.color)} if texture is None else {
        "type": "bitmap", "bitmap": mi.Bitmap(np.ascontiguousarray(texture, np.float32)), "raw": False,
        "filter_type": "bilinear", "wrap_mode": "repeat"}
    # two-sided: sheets (brims, masks) are seen from both sides
    return {"type": "twosided", "bsdf": {
        "type": "principled", "base_color": base,
        "roughness": mat.roughness, "metallic": mat.metallic, "specular": mat.specular, "sheen": mat.sheen}}


def _attached_mesh(att: AttachedMesh, key: str, world: np.ndarray) -> "mi.Mesh":
    """A Mitsuba mesh of ``att`` at (n, 3) ``world`` positions (uploaded again per frame)."""
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(_attached_bsdf(att.material, att.texture))
    mesh = mi.Mesh(key, len(world), len(att.faces), props=props, has_vertex_normals=True,
                   has_vertex_texcoords=att.uvs is not None)
    mp = mi.traverse(mesh)
    mp["vertex_positions"] = _floats(world)
    mp["vertex_normals"] = _floats(vertex_normals(world.astype(np.float32), att.faces))
    if att.uvs is not None:
        mp["vertex_texcoords"] = _floats(att.uvs)
    mp["faces"] = mi.UInt32(np.ascontiguousarray(att.faces, np.uint32).ravel())
    mp.update()
    return mesh


def _light_dict(light: Light, index: int) -> tuple[str, dict]:
    """(key, plugin dict) with radiometry calibrated so a white surface facing the light reads 2**ev."""
    gain = 2.0 ** light.ev
    tint = np.asarray(light.color if light.color is not None else L.kelvin_to_rgb(light.kelvin), dtype=np.float64)
    if light.kind == "envmap":
        env = read_linear_rgb(resolve_image(light.filename, "envmap"), "envmap")
        scale = gain / max(env_mean_radiance(env), 1e-6)
        mean_rgb = env.reshape(-1, 3).mean(axis=0)
        return "env", {"_tint": gain * mean_rgb / max(float(mean_rgb @ _LUMA), 1e-9),
                       "type": "envmap", "bitmap": mi.Bitmap(env), "scale": scale,
                       "to_world": mi.ScalarTransform4f(rotation_y(light.rotation_deg).tolist())}
    if light.kind == "sunsky":
        el, az = math.radians(light.sun_elevation_deg), math.radians(light.sun_azimuth_deg + light.rotation_deg)
        d = [math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)]
        # sunsky's sky is z-up in its local frame; rotate it to the world's +y up (sun_direction is world)
        return "env", {"_tint": gain * SUNLIGHT_TINT, "type": "sunsky", "sun_direction": d, "turbidity": light.turbidity,
                       "to_world": mi.ScalarTransform4f().rotate([1, 0, 0], -90),
                       "sun_scale": SUNSKY_CALIBRATION * gain, "sky_scale": SUNSKY_CALIBRATION * gain}
    if light.kind == "constant":
        return "env", {"_tint": gain * tint, "type": "constant", "radiance": {"type": "rgb", "value": (tint * gain).tolist()}}
    dist = float(np.linalg.norm(np.subtract(light.position, light.target)))
    key = f"light_{index}"
    if light.kind == "area":
        radiance = tint * gain * math.pi * dist**2 / light.size**2
        to_world = _mi_to_world(light.position, light.target, (0, 1, 0) if abs(
            np.subtract(light.target, light.position)[1]) < 0.99 * dist else (0, 0, 1)) @ mi.ScalarTransform4f().scale(
            [light.size / 2, light.size / 2, 1])
        return key, {"_tint": gain * tint, "type": "rectangle", "to_world": to_world,
                     "emitter": {"type": "area", "radiance": {"type": "rgb", "value": radiance.tolist()}}}
    intensity = {"type": "rgb", "value": (tint * gain * math.pi * dist**2).tolist()}
    if light.kind == "point":
        return key, {"_tint": gain * tint, "type": "point", "position": list(light.position), "intensity": intensity}
    return key, {"_tint": gain * tint, "type": "spot", "cutoff_angle": light.cutoff_deg, "intensity": intensity,
                 "to_world": _mi_to_world(light.position, light.target, (0, 1, 0))}


def _sensor_dict(cam: Camera, scene: Scene) -> dict:
    return {"type": "perspective", "fov": cam.fov_deg, "fov_axis": "x", "near_clip": 0.01, "far_clip": 100.0,
            # Mitsuba moves the principal point against its offset (measured: uv shifts by -offset)
            "principal_point_offset_x": -cam.principal_offset[0] / cam.width,
            "principal_point_offset_y": -cam.principal_offset[1] / cam.height,
            "to_world": _mi_to_world(cam.position, cam.target, cam.up),
            # Sample order is reproducible for both samplers since the scene keeps its object order
            # (see build_renderer): a fresh process, a cold kernel cache and a rebuilt scene give the
            # same image for the same seed (tested).
            "sampler": {"type": scene.sampler, "sample_count": pattern_spp(scene.sampler, scene.spp)},
            "film": {"type": "hdrfilm", "width": cam.width, "height": cam.height, "pixel_format": "rgba",
                     "rfilter": {"type": "box"}}}  # uncorrelated pixel noise (what OIDN expects)


def kernel_counts(history: list[dict]) -> dict[str, int]:
    """Kernels launched, and how many were compiled (not found in drjit's in-memory cache)."""
    jit = [h for h in history if "cache_hit" in h]
    return {"launched": len(jit), "compiled": sum(1 for h in jit if not h["cache_hit"] and not h.get("cache_disk"))}


def enable_kernel_history(on: bool = True) -> None:
    dr.set_flag(dr.JitFlag.KernelHistory, on)


def take_kernel_history() -> list[dict]:
    """drjit's kernel history since the last call (and clears it)."""
    return list(dr.kernel_history())


def set_render_threads(n: int) -> None:
    """Size drjit's thread pool and the OIDN denoiser's: a worker among N on a machine gets its
    share of the cores, so workers do not fight over every core (one Mitsuba process would
    otherwise use them all)."""
    dr.set_thread_count(max(1, int(n)))
    set_denoise_threads(max(1, int(n)))


def release_caches() -> None:
    """Free drjit's compiled-kernel and allocation caches.

    Every sequence builds a new scene whose per-sequence constants (light placement, materials)
    compile into new kernels; cached forever, they grow a worker's memory by about 1 MB per
    sequence. A worker calls this every few sequences; the next frame recompiles what it needs.
    Then the freed heap goes back to the system (``process.return_freed_memory``).
    """
    import gc

    from ..process import return_freed_memory

    gc.collect()  # drop unreferenced scenes first so their kernels and buffers can go
    dr.flush_kernel_cache()
    dr.flush_malloc_cache()
    return_freed_memory()


class FaceRenderer:
    """One sequence's Mitsuba scene; ``render_frame`` updates it and returns named arrays per camera."""

    def __init__(self, rig: FaceRig, scene: Scene, mi_scene, meshes: list[PartMesh], anchor: np.ndarray,
                 backgrounds: dict[str, np.ndarray | None], triangle_class: np.ndarray, triangle_cornea: np.ndarray,
                 white_balance: np.ndarray | None = None, hair: list[tuple[str, HairGroup, np.ndarray]] = ()):
        self.rig, self.scene, self.mi_scene, self.meshes = rig, scene, mi_scene, meshes
        self.hair = list(hair)  # (ribbon mesh key, its group, (S,) strand indices of the group in it)
        self._eye = np.asarray(scene.cameras[0].position, np.float64)  # hair ribbons face it
        self.white_balance = np.ones(3, np.float32) if white_balance is None else white_balance  # (3,) RGB gains
        self.anchor = anchor                  # (3,) rig-space face centre = world origin
        self.backgrounds = backgrounds        # camera name → (H, W, 3) or None (visible env)
        self.triangle_class = triangle_class  # (F,) uint8 segmentation class per rig triangle
        self.triangle_cornea = triangle_cornea  # (F,) bool: sclera triangle inside the cornea disc
        self.params = mi.traverse(mi_scene)
        self.shape_ids = np.array([int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(s))[0]) for s in self._shapes()])
        self.mesh_of_shape = {sid: i for i, sid in enumerate(self.shape_ids)}
        by_id = {sh.id(): sh for sh in mi_scene.shapes()}
        self.hair_ids = np.array([int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(by_id[k]))[0]) for k, _, _ in self.hair],
                                 np.int64)
        self.hair_class = np.array([g.seg_class for _, g, _ in self.hair], np.uint8)
        self.timings: dict[str, float] = {}
        # rig triangle of (mesh, primitive): _all_triangles[_mesh_offsets[mesh] + prim]
        self._all_triangles = np.concatenate([m.triangles for m in meshes])
        self._mesh_offsets = np.cumsum([0] + [len(m.triangles) for m in meshes[:-1]])
        self._pixel_rays: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        atts = scene.attachments
        self.attached_keys = attached_keys(scene)
        self.attached_ids = np.array([int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(s))[0])
                                      for s in self._shapes(self.attached_keys)], np.int64)
        self.attached_class = np.array([a.seg_class for a in atts], np.uint8)        # (A,)
        # (A + 1,) per attached mesh, then the entry of "none" (index -1)
        self.attached_code = np.array([ATTACHED_CODES.get(a.seg_class, OCCLUDER) for a in atts] + [0], np.int8)
        self.attached_clear = np.array([not a.hides_points for a in atts] + [False], bool)
        self.metered_ev: dict[str, float] = {}  # camera name → EV of its face metering (render.exposure)
        self.dense = None  # landmarks_dense.DenseLandmarks labelled every frame (build_renderer's dense_landmarks)
        self._eye_vertices = _eye_vertex_sets(rig)
        # triangles whose shading normals are the cornea's; their label normals are the mesh's own
        self._cornea_shaded = None if self._eye_vertices is None or CORNEA != "iris_coat" else \
            np.isin(rig.triangles, np.concatenate(self._eye_vertices)).any(axis=1)
        self._surface_normals: np.ndarray | None = None  # (V, 3) the last upload's mesh normals

    def _shapes(self, keys: list[str] | None = None) -> list:
        by_id = {s.id(): s for s in self.mi_scene.shapes()}
        return [by_id[k] for k in ([m.key for m in self.meshes] if keys is None else keys)]

    # ---- per-frame updates ---------------------------------------------------------------------
    def world_vertices(self, vertices: np.ndarray, head_pose: np.ndarray | None) -> np.ndarray:
        """(V, 3) rig-space vertices → world: centred on the face anchor, then the rigid head pose."""
        v = np.asarray(vertices, dtype=np.float64) - self.anchor
        if head_pose is not None:
            v = portable.matmul(v, np.asarray(head_pose)[:3, :3].T) + np.asarray(head_pose)[:3, 3]
        return v

    def _upload(self, world: np.ndarray, head_pose: np.ndarray | None = None) -> None:
        """Face vertices (V, 3) world and the hair strands rooted on them (rotated by ``head_pose``)."""
        normals = vertex_normals(world.astype(np.float32), self.rig.triangles)
        self._surface_normals = normals.copy()
        if self._cornea_shaded is not None:
            for idx, n in zip(self._eye_vertices, cornea_normals(eye_rings(self.rig), world, self._eye_vertices)):
                normals[idx] = n
        for m in self.meshes:
            self.params[f"{m.key}.vertex_positions"] = _floats(world[m.source])
            self.params[f"{m.key}.vertex_normals"] = _floats(normals[m.source])
        for key, att in zip(self.attached_keys, self.scene.attachments):
            if att.follow != "world":  # world props never move
                v = attached_world(att, self.anchor, world, self.rig.triangles, head_pose)
                self.params[f"{key}.vertex_positions"] = _floats(v)
                self.params[f"{key}.vertex_normals"] = _floats(vertex_normals(v.astype(np.float32), att.faces))
        rot = None if head_pose is None else np.asarray(head_pose)[:3, :3]
        for key, group, idx in self.hair:  # ribbons facing the first camera (``render.hair``)
            pos, nrm = ribbon_vertices(posed_strands(group, world, self.rig.triangles, rot)[idx], group.radius,
                                       self._eye)
            self.params[f"{key}.vertex_positions"] = _floats(pos)
            self.params[f"{key}.vertex_normals"] = _floats(nrm)
        self.params.update()

    def _set_cameras(self, cameras: tuple[Camera, ...]) -> None:
        self._eye = np.asarray(cameras[0].position, np.float64)  # hair ribbons face it
        for i, cam in enumerate(cameras):
            self.params[f"{self.scene.cameras[i].name}.to_world"] = _opaque_transform(cam.position, cam.target, cam.up)
        self.params.update()

    def _set_lights(self, lights: tuple[Light, ...]) -> None:
        """Per-frame light changes (same kinds as the scene's): pose, colour and EV of area/point/spot
        and constant lights, rotation of an envmap, sun direction of sunsky. Values are opaque."""
        if len(lights) != len(self.scene.lights) or any(a.kind != b.kind for a, b in zip(lights, self.scene.lights)):
            raise AugmentError("per-frame lights must match the scene's lights in count and kind")
        p = self.params
        for i, (light, old) in enumerate(zip(lights, self.scene.lights)):
            key = f"light_{i}"
            if light.kind == "envmap":
                if light.filename != old.filename:
                    raise AugmentError("an envmap's file cannot change per frame; build a new renderer")
                p["env.to_world"] = _opaque(mi.Transform4f(mi.Matrix4f(rotation_y(light.rotation_deg))))
                continue
            d = _light_dict(light, i)[1]
            if light.kind == "sunsky":
                p["env.sun_direction"] = _opaque(mi.Vector3f(d["sun_direction"]))
            elif light.kind == "constant":
                p["env.radiance.value"] = _opaque(mi.Color3f(d["radiance"]["value"]))
            elif light.kind == "area":
                p[f"{key}.to_world"] = _opaque(mi.Transform4f(mi.Matrix4f(np.array(d["to_world"].matrix))))
                p[f"{key}.emitter.radiance.value"] = _opaque(mi.Color3f(d["emitter"]["radiance"]["value"]))
            else:
                if light.kind == "point":
                    p[f"{key}.position"] = _opaque(mi.Point3f(d["position"]))
                else:
                    p[f"{key}.to_world"] = _opaque(mi.Transform4f(mi.Matrix4f(np.array(d["to_world"].matrix))))
                p[f"{key}.intensity.value"] = _opaque(mi.Color3f(d["intensity"]["value"]))
        p.update()

    # ---- passes --------------------------------------------------------------------------------
    def _render_rgb(self, index: int, spp: int, seed: int) -> np.ndarray:
        img = mi.render(self.mi_scene, sensor=index, spp=spp, seed=dr.opaque(mi.UInt32, seed))
        return np.array(img, dtype=np.float32)

    def _cast(self, origins: np.ndarray, dirs: np.ndarray) -> dict[str, np.ndarray]:
        """Cast (N, 3) rays; returns numpy hit records (t is inf on a miss)."""
        n = len(origins)
        if n < 16 or n % 16:
            # drjit compiles separate kernels for size 1 (scalar) and for sizes that are or are not a
            # multiple of the 16-wide vector; padding every cast to a multiple of 16 keeps one kernel
            m = max(16, -(-n // 16) * 16)
            o_pad, d_pad = np.zeros((m, 3), np.float32), np.tile(np.float32([0.0, 0.0, 1.0]), (m, 1))
            o_pad[:n], d_pad[:n] = origins, dirs
            return {k: v[:n] for k, v in self._cast(o_pad, d_pad).items()}
        ray = mi.Ray3f(mi.Point3f(*[_floats(origins[:, k]) for k in range(3)]),
                       mi.Vector3f(*[_floats(dirs[:, k]) for k in range(3)]))
        si = self.mi_scene.ray_intersect(ray)
        fields = (si.is_valid(), dr.reinterpret_array(mi.UInt32, si.shape), si.prim_index, si.t, si.p,
                  si.sh_frame.n, si.uv)
        dr.eval(*fields)  # one kernel for every field (each np.array() would re-trace the rays)
        valid = np.array(fields[0], dtype=bool)
        shape = np.array(fields[1], dtype=np.int64)
        lut = np.full(max(int(self.shape_ids.max()), int(self.attached_ids.max(initial=0)), int(shape.max(initial=0)))
                      + 1, -1)
        lut[self.shape_ids] = np.arange(len(self.shape_ids))
        mesh = np.where(valid, lut[shape], -1)
        lut[:] = -1
        lut[self.attached_ids] = np.arange(len(self.attached_ids))
        attached = np.where(valid, lut[shape], -1)
        prim = np.array(fields[2], dtype=np.int64)
        ok = valid & (mesh >= 0)
        tri = np.full(len(valid), -1)
        tri[ok] = self._all_triangles[self._mesh_offsets[mesh[ok]] + prim[ok]]
        hair = np.zeros(len(valid), np.uint8)
        for sid, cls in zip(self.hair_ids, self.hair_class):
            hair[valid & (shape == sid)] = cls
        return {"valid": ok, "any": valid, "hair": hair, "t": np.where(valid, np.array(fields[3], dtype=np.float64), np.inf),
                "p": np.array(fields[4], dtype=np.float32).T, "n": np.array(fields[5], dtype=np.float32).T,
                "uv": np.array(fields[6], dtype=np.float32).T, "triangle": tri, "attached": attached,
                # index -1 (no attached mesh) picks the tables' last entry: not clear, code 0
                "see_through": self.attached_clear[attached], "attached_code": self.attached_code[attached]}

    def _label_pass(self, cam: Camera, world: np.ndarray) -> dict[str, np.ndarray]:
        """Exact labels: one ray per pixel centre plus one per landmark point, traced together (one launch
        per eyelash layer) because on the CPU every launch costs as much as thousands of rays."""
        K = L.intrinsics(cam.width, cam.height, cam.fov_deg, cam.principal_offset)
        R, t = L.look_at_extrinsics(np.array(cam.position), np.array(cam.target), np.array(cam.up))
        centre = -R.T @ t
        origins, d_world = self._rays_through_pixel_centres(cam, K, R, centre)
        lm, lm_eps, sizes = point_targets(self.rig, world, centre, self.dense)
        lm_dist = np.linalg.norm(lm - centre, axis=1)
        lm_dirs = ((lm - centre) / lm_dist[:, None]).astype(np.float32)
        n_pix, n_lm = len(origins), len(lm)
        # with hair: BUNDLE² rays over each landmark's pixel measure how much of it hair covers
        b_dirs = bundle_rays(L.project(lm, K, R, t)[0], K, R) if self.hair else np.zeros((0, 3), np.float32)
        see_all = np.zeros(n_pix + n_lm + len(b_dirs), bool)
        see_all[n_pix:n_pix + n_lm] = True
        lm_origins = np.broadcast_to(centre, (n_lm + len(b_dirs), 3)).astype(np.float32)
        both = cast_through_lashes(self._cast, self.rig.triangle_parts, np.concatenate([origins, lm_origins]),
                                         np.concatenate([d_world, lm_dirs, b_dirs]), see_all)
        pix = {k: v[:n_pix] for k, v in both.items()}
        if self._cornea_shaded is not None:
            surface_normals(pix, self._cornea_shaded, world, self.rig.triangles, self._surface_normals)
        out = pixel_labels(pix, cam, R, centre, self.triangle_class, self.triangle_cornea, self.attached_class)
        lm_hit = {k: v[n_pix:n_pix + n_lm] for k, v in both.items()}
        cover = None
        if self.hair:
            cover = hair_coverage(both["hair"][n_pix + n_lm:], both["t"][n_pix + n_lm:], lm_dist, OCCLUSION_EPS_M)
        out.update(point_labels(self.rig, world, lm, lm_eps, sizes, lm_hit, self.triangle_cornea, K, R, t, cam,
                                self.scene.material.pupil_fraction, cover, out["seg"]))
        return out

    def _rays_through_pixel_centres(self, cam: Camera, K: np.ndarray, R: np.ndarray, centre: np.ndarray
                                    ) -> tuple[np.ndarray, np.ndarray]:
        """``arrays.pixel_centre_rays``, cached per camera pose (most sequences keep their cameras still)."""
        key = (cam.position, cam.target, cam.up, cam.width, cam.height, cam.fov_deg, cam.principal_offset)
        if key not in self._pixel_rays:
            if len(self._pixel_rays) > 16:
                self._pixel_rays.clear()
            self._pixel_rays[key] = pixel_centre_rays(cam, K, R, centre)
        return self._pixel_rays[key]

    def render_frame(self, vertices: np.ndarray, head_pose: np.ndarray | None = None, *, frame_index: int = 0,
                     prev_vertices: np.ndarray | None = None, prev_pose: np.ndarray | None = None,
                     cameras: tuple[Camera, ...] | None = None, lights: tuple[Light, ...] | None = None,
                     rgb: bool = True) -> dict[str, dict[str, np.ndarray]]:
        """Render one frame for every camera.

        vertices: (V, 3) rig-space metres; head_pose: (4, 4) world transform about the face centre.
        prev_*: the previous frame, used for motion blur when ``scene.shutter`` > 0 (the shutter is open
        over the last ``shutter`` fraction of the frame interval). ``cameras`` overrides the poses of the
        scene's cameras for this frame (same count and resolution); ``lights`` the scene's lights (same
        count and kinds; see ``_set_lights``). Returns {camera name: arrays}.
        """
        scene = self.scene
        cameras = scene.cameras if cameras is None else cameras
        if len(cameras) != len(scene.cameras) or any(
                (a.width, a.height, a.fov_deg) != (b.width, b.height, b.fov_deg) for a, b in zip(cameras, scene.cameras)):
            raise AugmentError("per-frame cameras must match the scene's cameras in count, resolution and fov")
        t0 = time.perf_counter()
        self._set_cameras(cameras)
        if lights is not None:
            self._set_lights(lights)
        world = self.world_vertices(vertices, head_pose)
        accum, t_up, t_rgb = self._rgb_passes(cameras, world, vertices, head_pose, prev_vertices, prev_pose,
                                              frame_index, rgb)
        t_lab, t_post = 0.0, 0.0
        out = {}
        for i, cam in enumerate(cameras):
            ta = time.perf_counter()
            arrays = self._label_pass(cam, world)
            t_lab += time.perf_counter() - ta
            ta = time.perf_counter()
            arrays["head_pose"] = np.eye(4) if head_pose is None else np.asarray(head_pose, dtype=np.float64)
            if rgb:
                arrays.update(finish_rgb(accum[i], scene, self.white_balance, self.backgrounds[scene.cameras[i].name],
                                         self._meter(scene.cameras[i].name, accum[i], arrays["seg"])))
            out[cam.name] = arrays
            t_post += time.perf_counter() - ta
        self.timings = {"upload": t_up, "rgb": t_rgb, "labels": t_lab, "post": t_post, "total": time.perf_counter() - t0}
        return out

    def _meter(self, name: str, rgba: np.ndarray, seg: np.ndarray) -> float:
        """EV the face metering adds for camera ``name``: metered on its first frame that shows enough skin
        and held (``metered_ev``); 0 for ``metering: fixed`` and until a face is seen."""
        if self.scene.metering != "face":
            return 0.0
        if name not in self.metered_ev:
            ev = face_meter_ev(rgba[..., :3] * (2.0 ** self.scene.exposure_ev) * self.white_balance, seg,
                               self.scene.material.skin_tone)
            if ev is None:
                return 0.0
            self.metered_ev[name] = ev
        return self.metered_ev[name]

    def _shutter_substeps(self, world: np.ndarray, vertices: np.ndarray, head_pose: np.ndarray | None,
                          prev_vertices: np.ndarray | None, prev_pose: np.ndarray | None
                          ) -> list[tuple[np.ndarray, np.ndarray | None]]:
        """((V, 3) world vertices, head pose) at each motion-blur sub-step: over the last ``shutter``
        fraction of the frame interval when blur is on and a previous frame is given, else just the frame's."""
        scene = self.scene
        if not (scene.shutter > 0 and prev_vertices is not None and scene.blur_steps > 1):
            return [(world, head_pose)]
        subs = []
        for k in range(scene.blur_steps):
            s = 1.0 - scene.shutter + scene.shutter * (k + 0.5) / scene.blur_steps
            pose = None if head_pose is None else blend_pose(prev_pose if prev_pose is not None else head_pose,
                                                               head_pose, s)
            subs.append((self.world_vertices(np.asarray(prev_vertices) * (1 - s) + np.asarray(vertices) * s, pose), pose))
        return subs

    def _rgb_passes(self, cameras: tuple[Camera, ...], world: np.ndarray, vertices: np.ndarray,
                    head_pose: np.ndarray | None, prev_vertices: np.ndarray | None, prev_pose: np.ndarray | None,
                    frame_index: int, rgb: bool) -> tuple[list[np.ndarray], float, float]:
        """Upload and path-trace every sub-step for every camera; leaves the scene at ``world`` (the
        frame's end, which the label pass sees). Returns ((H, W, 4) accumulated images per camera, upload s,
        render s)."""
        scene = self.scene
        subs = self._shutter_substeps(world, vertices, head_pose, prev_vertices, prev_pose)
        spp = pattern_spp(scene.sampler, max(1, scene.spp // len(subs)))  # what the sampler takes, no warning
        accum = [np.zeros((c.height, c.width, 4), np.float32) for c in cameras] if rgb else []
        t_up, t_rgb = 0.0, 0.0
        if not rgb:  # labels only: the frame's end is all they see
            ta = time.perf_counter()
            self._upload(world, head_pose)
            return accum, time.perf_counter() - ta, 0.0
        for k, (sub, sub_pose) in enumerate(subs):
            ta = time.perf_counter()
            self._upload(sub, sub_pose)
            t_up += time.perf_counter() - ta
            ta = time.perf_counter()
            for i in range(len(cameras)):
                seed = (scene.seed * 1_000_003 + frame_index * 7919 + i * 131 + k) % 2**31
                accum[i] += self._render_rgb(i, spp, seed) / len(subs)
            t_rgb += time.perf_counter() - ta
        if len(subs) > 1:
            self._upload(world, head_pose)
        return accum, t_up, t_rgb

    def bare_render(self, index: int = 0, seed: int = 0) -> np.ndarray:
        """Plain ``mi.render`` of the current scene state (benchmark baseline)."""
        return self._render_rgb(index, pattern_spp(self.scene.sampler, self.scene.spp), seed)


def attached_keys(scene: Scene) -> list[str]:
    """Mitsuba keys of the scene's attached meshes (after the rig's parts in the scene's fixed order)."""
    return [f"attached_{i}_{a.name}" for i, a in enumerate(scene.attachments)]


def _eye_vertex_sets(rig: FaceRig) -> tuple[np.ndarray, np.ndarray] | None:
    """Each eye's iris and pupil vertices (right eye x < 0 first, as ``eye_rings``), or None."""
    eye = rig.part_vertices("iris", "pupil")
    x = rig.canonical[eye, 0]
    if not ((x < 0).any() and (x > 0).any()):
        return None
    return eye[x < 0], eye[x > 0]


def _add_environment_xml(sdict: dict, path: str) -> None:
    """Add the shapes (with their BSDFs and area lights) and other emitters of a Mitsuba XML scene."""
    from pathlib import Path

    if not Path(path).is_file():
        raise InputError(f"scene environment_xml {path!r} does not exist")
    try:
        env = mi.load_file(str(path), parallel=False, optimize=False)  # fixed order (see build_renderer)
    except RuntimeError as exc:
        raise InputError(f"scene environment_xml {path!r}: not a loadable Mitsuba scene ({exc})") from exc
    for i, shape in enumerate(env.shapes()):
        sdict[f"xml_shape_{i}"] = shape
    for i, emitter in enumerate(env.emitters()):
        if emitter.get_shape() is None:  # area lights come with their shapes
            sdict[f"xml_emitter_{i}"] = emitter


HAIR_MAX_DEPTH = 4
"""Path depth (``scene.max_depth`` when lower) of a head with hair strands. Paths in hair scatter from
strand to strand up to the full depth, each scattering a BSDF sample, a light sample and a shadow ray
through the ribbons, and after three little light is left. Side by side in one process
(benchmarks/render/hair_profile.py, medium hair and a beard) depth 4 took the hair frame from 1.73x to
1.26x the bare one; hair_cost.py's ratios did not resolve the change under load (BENCHMARKS.md)."""
GREY_MELANIN = (0.02, 0.01)
"""(eumelanin, pheomelanin) of unpigmented strands: white hair is a nearly clear fibre."""


def _hair_ribbons(key: str, group: HairGroup, idx: np.ndarray, bsdf: dict, rig: FaceRig, rest_world: np.ndarray,
                  eye: np.ndarray) -> "mi.Mesh":
    """One ribbon mesh (``render.hair``) holding strands ``idx`` of ``group`` at rest, facing ``eye`` (3,)."""
    faces, uv = ribbon_layout(len(idx), group.points.shape[1])
    pos, nrm = ribbon_vertices(posed_strands(group, rest_world, rig.triangles)[idx], group.radius, eye)
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(bsdf)
    mesh = mi.Mesh(key, len(pos), len(faces), props=props, has_vertex_normals=True, has_vertex_texcoords=True)
    mp = mi.traverse(mesh)
    mp["vertex_positions"], mp["vertex_normals"] = _floats(pos), _floats(nrm)
    mp["vertex_texcoords"], mp["faces"] = _floats(uv), mi.UInt32(faces.ravel())
    mp.update()
    return mesh


def _add_hair(sdict: dict, groups: tuple[HairGroup, ...], rig: FaceRig, rest_world: np.ndarray, eye: np.ndarray
              ) -> list[tuple[str, HairGroup, np.ndarray]]:
    """Add each hair group as up to two ribbon meshes (pigmented strands, grey strands), each with a
    ``hair`` BSDF; returns (key, group, strand indices) per shape."""
    out = []
    for group in groups:
        for grey, (eu, pheo) in ((False, (group.eumelanin, group.pheomelanin)), (True, GREY_MELANIN)):
            idx = np.flatnonzero(group.grey == grey)
            if len(idx) == 0:
                continue
            key = f"hair_{group.name}{'_grey' if grey else ''}"
            bsdf = {"type": "hair", "eumelanin": float(eu), "pheomelanin": float(pheo)}
            sdict[key] = _hair_ribbons(key, group, idx, bsdf, rig, rest_world, eye)
            out.append((key, group, idx))
    return out


def build_renderer(rig: FaceRig, scene: Scene, appearance: Appearance, *, rest_vertices: np.ndarray | None = None,
                   dense_landmarks: int = 0) -> FaceRenderer:
    """Build the Mitsuba scene for one sequence from plain data; nothing is drawn here.

    appearance: the head's colours and skin maps, drawn in the scene layer (``scene.assets.appearance``;
    ``run.scene_build.scene_renderer`` draws them and calls this). rest_vertices: (V, 3) rig-space rest
    face (identity applied; default the canonical face) used for the face anchor. dense_landmarks: how
    many dense points (``render.landmarks_dense``) every frame labels (0: none).
    """
    if mi.variant().startswith("scalar"):
        raise AugmentError("the label pass casts rays in bulk and needs llvm_ad_rgb or cuda_ad_rgb, not scalar_rgb; "
                           "install LLVM >= 16 (e.g. apt-get install libllvm19)")
    rest = rig.canonical if rest_vertices is None else np.asarray(rest_vertices, np.float32)
    anchor = portable.mean_axis(rest[rig.landmarks].astype(np.float64), axis=0)
    look = appearance
    color, cornea, roughness = look.vertex_color, look.vertex_cornea, look.vertex_roughness
    tri_cornea = (rig.triangle_parts == PART_ID["sclera"]) & (cornea[rig.triangles].mean(axis=1) > 0.5)
    # the clear disc goes (its iris is lit directly); its rim stays, blending shell into thin dielectric
    meshes = split_parts(rig, skip=(tri_cornea & (cornea[rig.triangles].min(axis=1) >= 0.5)) if CORNEA == "iris_coat"
                         else None)
    groups = grow_hair(rig, rest, scene.hair)
    depth = min(scene.max_depth, HAIR_MAX_DEPTH) if groups else scene.max_depth
    sdict: dict = {"type": "scene", "integrator": {"type": "path", "max_depth": depth,
                                                   "hide_emitters": scene.background.kind != "env"}}
    for cam in scene.cameras:
        sdict[cam.name] = _sensor_dict(cam, scene)
    tints = []
    for i, light in enumerate(scene.lights):
        key, d = _light_dict(light, i)
        tints.append(d.pop("_tint"))
        # Lights are calibrated to the irradiance they give the face, so 2**ev is their share of it:
        # sampling them in that proportion (instead of uniformly) cuts noise several-fold.
        (d["emitter"] if "emitter" in d else d)["sampling_weight"] = 2.0 ** light.ev
        sdict[key] = d
    rest_world = (rest - anchor).astype(np.float32)
    normals = vertex_normals(rest_world, rig.triangles)
    for m in meshes:
        props = mi.Properties()
        props["bsdf"] = mi.load_dict(_bsdf(PART_NAMES[m.part], scene, scene.material.eye_roughness, look.skin,
                                           look.iris))
        mesh = mi.Mesh(m.key, len(m.source), len(m.faces), props=props, has_vertex_normals=True,
                       has_vertex_texcoords=True)
        mp = mi.traverse(mesh)
        mp["vertex_positions"] = mi.Float(rest_world[m.source].ravel())
        mp["vertex_normals"] = mi.Float(normals[m.source].ravel())
        mp["vertex_texcoords"] = mi.Float(m.uvs.ravel())
        mp["faces"] = mi.UInt32(m.faces.ravel())
        mp.update()
        mesh.add_attribute("vertex_color", 3, mi.Float(color[m.source].ravel()))
        mesh.add_attribute("vertex_cornea", 1, mi.Float(cornea[m.source]))
        mesh.add_attribute("vertex_roughness", 1, mi.Float(roughness[m.source]))
        sdict[m.key] = mesh
    for key, att in zip(attached_keys(scene), scene.attachments):
        sdict[key] = _attached_mesh(att, key, attached_world(att, anchor, rest_world, rig.triangles, None))
    hair = _add_hair(sdict, groups, rig, rest_world,
                     np.asarray(scene.cameras[0].position, np.float64))
    if scene.environment_xml:
        _add_environment_xml(sdict, scene.environment_xml)
    try:
        # Scene-load "optimisation" reorders shapes (and the emitters of area lights with them)
        # differently from build to build (2 orders in 16 builds, measured), so the same random
        # number picked another light: a different noise pattern for the same seed. Loading without
        # it, serially, keeps the dict's order: lights, then parts.
        mi_scene = mi.load_dict(sdict, parallel=False, optimize=False)
    except RuntimeError as exc:
        raise InputError(f"scene {scene.name!r}: Mitsuba refused it ({str(exc).splitlines()[-1]})") from exc
    backgrounds = {c.name: background_image(scene.background, c.width, c.height) for c in scene.cameras}
    tri_class = L.part_to_class()[rig.triangle_parts]
    painted = painted_hair_class(rig, rest, scene.hair)  # hair colour between the strands
    tri_class[painted > 0] = painted[painted > 0]
    renderer = FaceRenderer(rig, scene, mi_scene, meshes, anchor, backgrounds, tri_class, tri_cornea,
                            white_balance_gains(scene, tints), hair)
    renderer.dense = dense_points(rig, dense_landmarks) if dense_landmarks else None
    return renderer


def mitsuba_camera_check(renderer: FaceRenderer, index: int, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mitsuba's own view of camera ``index`` (for tests of K/extrinsics, independent of labels.py):
    ((H, W) bool hit mask from ``sensor.sample_ray`` at pixel centres, (N, 2) pixel positions of world
    ``points`` from ``sensor.sample_direction``)."""
    sensor = renderer.mi_scene.sensors()[index]
    cam = renderer.scene.cameras[index]
    ys, xs = np.mgrid[0:cam.height, 0:cam.width]
    pos = mi.Point2f(_floats((xs.ravel() + 0.5) / cam.width), _floats((ys.ravel() + 0.5) / cam.height))
    ray, _ = sensor.sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
    hit = np.array(renderer.mi_scene.ray_intersect(ray).is_valid(), dtype=bool).reshape(cam.height, cam.width)
    it = dr.zeros(mi.Interaction3f, len(points))
    it.p = mi.Point3f(*[_floats(points[:, k]) for k in range(3)])
    ds, _ = sensor.sample_direction(it, mi.Point2f(0.5, 0.5))
    return hit, np.array(ds.uv, dtype=np.float64).T
