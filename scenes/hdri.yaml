# HDRI-lit: an indoor photo studio environment map, visible as the background.
spp: 32
denoise: true
cameras:
  - {name: cam0, distance: 0.6, yaw_deg: 0, pitch_deg: 2, fov_deg: 26, width: 256, height: 256}
lights:
  - {kind: envmap, filename: brown_photostudio_02_1k.hdr, rotation_deg: 120, ev: 0.0}
background: {kind: env}
