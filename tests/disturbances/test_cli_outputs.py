"""``trial --disturbance`` with the trial's other outputs (plan export, series)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest


@pytest.mark.slow
def test_disturbed_trial_exports_its_plan_and_series(tmp_path: Path) -> None:
    spec = tmp_path / "push.toml"
    spec.write_text(
        '[disturbance]\nkind = "impulse"\nrate_hz = 2.0\nmagnitude_n = 60.0\n'
        'direction = "sphere"\nduration_s = 0.05\nstart_s = 0.2\n'
    )
    plan, series = tmp_path / "plan.json", tmp_path / "series.npz"
    out = subprocess.run(
        [sys.executable, "-m", "microgait.cli", "trial", "--robot", "ypp", "--course-seed", "2",
         "--strides", "1", "--json", "--disturbance", str(spec), "--plan-out", str(plan),
         "--series", str(series)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    pushes = result["disturbances"]
    assert pushes and all(p["kind"] == "impulse" for p in pushes)
    assert json.loads(plan.read_text())["strides"]  # the executed stride was exported
    assert len(np.load(series)["time"]) > 10
