# Tiny renders used by the tests: two takes through the built-in rig, three scene templates.
name: regression
seed: 7
sequences: 3
rig: builtin
decoder: rig
performance:
  source: {dist: choice, values: [take, interpolate]}
  takes:
    - ../../shared/performances/livelinkface-alexdjulin/apfel.csv
    - ../../shared/performances/livelinkface-alexdjulin/facial.csv
timing: {duration_s: 0.2, fps: 20}
scene:
  template: {dist: choice, values: [studio, office, outdoor]}
  ranges: {yaw_deg: [-20, 20]}
render: {width: 48, height: 48, spp: 2, denoise: false}  # exact RGB comparisons in the tests
output:
  images: [png, exr]
  geometry: [npz]
  dense_landmarks: 32  # carried through the writer, the loader and the WebDataset export
