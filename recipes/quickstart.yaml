# Quickstart: the built-in head and its shipped motion model, no downloads. A few short sequences
# of sampled performances under randomised studio/office/outdoor scenes; a few minutes on 2 cores.
name: quickstart
seed: 2
sequences: 6
rig: builtin
identity: {source: prior, temperature: 1.0}
performance: {source: sample, temperature: 1.0}
timing:
  duration_s: {dist: uniform, low: 1.0, high: 1.5}
  fps: 15
head_pose: {rotation_std_deg: [12, 6, 3], translation_std_m: [0.005, 0.005, 0.005], timescale_s: 0.8}
scene:
  template: {dist: choice, values: [studio, office, outdoor, overcast]}
  randomize: true
render: {width: 160, height: 160, spp: 16}
output:
  images: [png]
  geometry: [npz]
