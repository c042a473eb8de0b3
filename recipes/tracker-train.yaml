# A tracker-training corpus on the ICT face: real takes and their interpolations on random ICT
# identities, head motion, every scene template including real HDR environments, all label
# passes, float EXRs beside the PNGs. Sized for a cluster (use --workers N or many machines).
name: tracker-train
seed: 2026
sequences: 2000
rig: ict
decoder: rig
identity: {source: prior, temperature: 1.0}
performance:
  source: {dist: choice, values: [take, interpolate], weights: [3, 1]}
  takes: [../../shared/performances/*/*.csv]
timing:
  duration_s: {dist: uniform, low: 2.0, high: 4.0}
  fps: {dist: choice, values: [25, 30, 60], weights: [1, 3, 1]}
head_pose: {rotation_std_deg: [20, 10, 5], translation_std_m: [0.01, 0.01, 0.01], timescale_s: 0.7}
scene:
  template: {dist: choice, values: [studio, office, outdoor, overcast, night, hdri], weights: [2, 2, 2, 1, 1, 3]}
  randomize: true
  ranges: {yaw_deg: [-50, 50], pitch_deg: [-20, 25]}
  hdri: [../../shared/hdri/*.hdr]
  shutter: {dist: choice, values: [0.0, 0.5], weights: [3, 1]}
render: {width: 256, height: 256, spp: 64, denoise: true}
output:
  images: [png, exr]
  geometry: [npz]
