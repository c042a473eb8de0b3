# Multi-view studio rig: three calibrated cameras (frontal, 35 degrees to each side), every view labelled.
spp: 32
denoise: true
cameras:
  - {name: front, distance: 0.55, yaw_deg: 0, pitch_deg: 3, fov_deg: 26, width: 256, height: 256}
  - {name: left, distance: 0.6, yaw_deg: 35, pitch_deg: 5, fov_deg: 26, width: 256, height: 256}
  - {name: right, distance: 0.6, yaw_deg: -35, pitch_deg: 5, fov_deg: 26, width: 256, height: 256}
lights:
  - {kind: area, position: [0.45, 0.35, 0.55], size: 0.5, kelvin: 5200, ev: 0.0}
  - {kind: area, position: [-0.6, 0.05, 0.45], size: 0.7, kelvin: 6500, ev: -1.6}
  - {kind: area, position: [-0.25, 0.45, -0.6], size: 0.3, kelvin: 7000, ev: -0.5}
  - {kind: constant, kelvin: 6500, ev: -3.5}
background: {kind: gradient, color: [0.20, 0.20, 0.21], color2: [0.06, 0.06, 0.065]}
