"""Regenerate the shipped built-in head, augment/assets/builtin_rig.npz, from the procedural code.

    python scripts/make_builtin_rig.py [--out PATH]

Run it only when the head's code changes on purpose: the shipped checkpoint and golden images are
tied to the file's geometry (see augment/rig/builtin.py).
"""

from __future__ import annotations

import argparse

from augment.rig.builtin import SHIPPED, generate_builtin_rig
from augment.rig.io import save_rig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(SHIPPED))
    rig = generate_builtin_rig()
    path = save_rig(rig, ap.parse_args().out)
    print(f"wrote {path} (fingerprint {rig.fingerprint()}, {rig.n_vertices} vertices)")


if __name__ == "__main__":
    main()
