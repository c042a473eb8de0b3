# Office by a window: a large cool window on one side, warm ceiling light, dim interior bounce.
spp: 32
denoise: true
cameras:
  - {name: cam0, distance: 0.6, yaw_deg: -10, pitch_deg: 6, fov_deg: 28, width: 256, height: 256}
lights:
  - {kind: area, position: [-1.0, 0.3, 0.6], size: 1.2, kelvin: 7000, ev: -0.2}
  # a ceiling panel, not a bare point: a point source cast a hard-edged nose shadow across a cheek
  - {kind: area, position: [0.3, 1.2, 0.4], target: [0.1, 0.0, 0.1], size: 0.6, kelvin: 3200, ev: -1.5}
  - {kind: constant, kelvin: 4500, ev: -2.5}
background: {kind: noise, color: [0.30, 0.27, 0.22], color2: [0.12, 0.13, 0.15], noise_scale: 5.0}
