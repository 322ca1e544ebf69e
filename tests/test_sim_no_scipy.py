"""The simulator's import path stays free of scipy (issue 25: ``dry-run`` and ``validate`` start fast).

Which bug makes this fail: any module the sim backend imports at start-up
(step model, plant, traction, …) doing ``from scipy… import …`` at module
level again.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from airo_mission.backends.sim.step_model import causal_convolution


def test_importing_the_sim_backend_leaves_scipy_out_of_sys_modules() -> None:
    code = (
        "import sys, airo_mission.backends.sim.backend\n"
        "print(','.join(sorted(m for m in sys.modules if m == 'scipy' or m.startswith('scipy.'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == "", f"scipy modules imported by the sim backend: {out.stdout.strip()[:200]}"


@pytest.mark.parametrize(("support", "length"), [(650, 3650), (1, 50), (40_000, 30_001)])
def test_causal_convolution_is_the_direct_sum(support: int, length: int) -> None:
    """Both branches (direct sum, FFT for long releases) against an independent reference."""
    rng = np.random.default_rng(7)
    impulses = np.zeros(length)
    impulses[: min(support, length)] = rng.random(min(support, length))
    kernel = rng.random(length)
    got = causal_convolution(impulses, kernel)
    assert got.shape == (length,)
    idx = np.array([0, 1, length // 3, length - 1])
    want = [sum(impulses[k] * kernel[i - k] for k in range(i + 1)) for i in idx]
    assert got[idx] == pytest.approx(want, rel=1e-10, abs=1e-12)


def test_causal_convolution_of_no_impulse_is_zero() -> None:
    assert not causal_convolution(np.zeros(10), np.ones(10)).any()
