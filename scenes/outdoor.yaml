# Outdoor: procedural sun and sky (Mitsuba sunsky), sun high to the side; a soft foliage-like backdrop
# (sunsky has no ground, so a visible sky would be black below the horizon).
spp: 32
denoise: true
cameras:
  - {name: cam0, distance: 0.6, yaw_deg: 15, pitch_deg: 0, fov_deg: 26, width: 256, height: 256}
lights:
  - {kind: sunsky, sun_elevation_deg: 40, sun_azimuth_deg: 50, turbidity: 3.0, ev: 0.0}
background: {kind: noise, color: [0.20, 0.24, 0.12], color2: [0.35, 0.42, 0.50], noise_scale: 6.0}
