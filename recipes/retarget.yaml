# Real Live Link takes retargeted onto new ICT identities: every sequence is a window of a captured
# performance (blend weights kept as labels) on a face drawn from the ICT identity prior.
# Paths are relative to this file; point them at your own takes.
name: retarget
seed: 1
sequences: 20
rig: ict
decoder: rig
identity: {source: prior, temperature: 1.0}
performance:
  source: take
  takes: [../../shared/performances/*/*.csv]
timing:
  duration_s: {dist: uniform, low: 2.0, high: 4.0}
  fps: 30
scene:
  template: {dist: choice, values: [studio, office, overcast]}
render: {width: 256, height: 256, spp: 32}
output:
  images: [png]
  geometry: [npz]
