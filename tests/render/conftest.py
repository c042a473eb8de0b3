"""Render test fixtures: both real rigs, small cameras, and a frame of real Live Link weights."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="session")
def render_ict(ict_dir):
    """The ICT Face Model Light rig (imported from the shared archive, cached natively)."""
    from augment.rig.ict import ict_rig

    return ict_rig(ict_dir)


@pytest.fixture(scope="session")
def render_builtin():
    """The procedural built-in head."""
    from augment.rig.builtin import builtin_rig

    return builtin_rig()


@pytest.fixture(scope="session")
def apfel_take(perf_dir, render_ict):
    """The real 'apfel' Live Link take mapped onto ICT at 30 fps."""
    from augment.perf.livelink import import_take

    return import_take(perf_dir / "livelinkface-alexdjulin" / "apfel.csv", render_ict, 30.0)


@pytest.fixture(scope="session")
def talking_frames(apfel_take):
    """(3, E) weights of three consecutive real frames with the mouth open (largest jawOpen)."""
    jaw = apfel_take.weights[:, apfel_take.names.index("jawOpen")]
    f = int(np.clip(np.argmax(jaw), 1, len(jaw) - 2))
    return apfel_take.weights[f - 1:f + 2]
