# Night / low light: a dim warm street lamp from above-side, faint blue moonlit sky, dark background.
spp: 48
denoise: true
exposure_ev: 0.5
cameras:
  - {name: cam0, distance: 0.6, yaw_deg: 5, pitch_deg: 2, fov_deg: 26, width: 256, height: 256}
lights:
  - {kind: spot, position: [0.5, 0.9, 0.6], kelvin: 2700, ev: -1.0, cutoff_deg: 35}
  - {kind: envmap, filename: narrow_moonlit_road_1k.hdr, rotation_deg: 90, ev: -3.0}
background: {kind: gradient, color: [0.010, 0.012, 0.020], color2: [0.002, 0.002, 0.003]}
