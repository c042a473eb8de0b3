"""The leaf I/O layer below every stage: atomic writes and paths (``paths``), typed npz (``npz``), JSON,
YAML, images and meshes (``files``). It imports nothing of the package but ``errors``."""
