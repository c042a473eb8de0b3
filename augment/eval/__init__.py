"""Sim-to-real evaluation: a 68-point landmark network trained on a dataset's frames and measured on
real photographs (300-W format). A leaf: it reads datasets through ``augment.dataset`` and never
imports ``render/``, ``motion/`` or mitsuba."""
