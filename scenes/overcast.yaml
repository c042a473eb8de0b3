# Overcast: soft HDR sky (Poly Haven kloofendal_overcast), visible behind the head.
spp: 32
denoise: true
cameras:
  - {name: cam0, distance: 0.6, yaw_deg: 0, pitch_deg: 2, fov_deg: 26, width: 256, height: 256}
lights:
  - {kind: envmap, filename: kloofendal_overcast_1k.hdr, rotation_deg: 0, ev: -0.6}
background: {kind: env}
