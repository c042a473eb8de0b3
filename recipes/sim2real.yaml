# Training frames for the sim-to-real landmark benchmark (benchmarks/sim2real.py, `augment eval
# sim2real`): the ICT face on random identities, wide head and camera pose (camera yaw ±60°, head
# roll), expressions from sampled codes, real takes and their interpolations, every scene template
# and HDR environment. Frames are sub-sampled in time (short sequences at a low frame rate), so a
# set of ~1,000 frames spans ~150 identities, performances and scenes instead of a few long takes.
# Paths are relative to this file; the takes and HDRIs are those in ../shared.
name: sim2real
seed: 22
sequences: 150
rig: ict
decoder: model
identity: {source: prior, temperature: 1.0}
performance:
  source: {dist: choice, values: [sample, take, interpolate], weights: [1, 2, 1]}
  takes: [../../shared/performances/*/*.csv]
timing:
  duration_s: {dist: uniform, low: 1.5, high: 2.5}
  fps: 4
head_pose: {rotation_std_deg: [20, 12, 10], translation_std_m: [0.01, 0.01, 0.01], timescale_s: 0.4}
scene:
  template: {dist: choice, values: [studio, office, outdoor, overcast, night, hdri], weights: [2, 2, 2, 1, 1, 3]}
  randomize: true
  ranges: {yaw_deg: [-60, 60], pitch_deg: [-25, 25], distance_scale: [0.8, 1.3]}
  hdri: [../../shared/hdri/*.hdr]
  shutter: {dist: choice, values: [0.0, 0.5], weights: [3, 1]}
render: {width: 160, height: 160, spp: 8, denoise: true}
output:
  images: [png]
  geometry: [npz]
