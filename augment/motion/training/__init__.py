"""Training: its config (``train``), the loop (``loop``), data and window augmentation (``data``,
``window_aug``), latent Gaussians (``latents``), checkpoint averaging (``average``) and the
checkpoint format (``checkpoint``, the only model I/O)."""
