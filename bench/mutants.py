"""Do the tests catch what they must? Small deliberate bugs (mutants), each must make a test fail.

Each mutant changes one line of the engine (a failure trigger delayed or
disabled, the RC filter bypassed, two telemetry columns swapped), runs the
tests that should notice, restores the file, and reports whether they did.
Prints one JSON document: ``{"mutants": {name: "caught" | "NOT caught"}, "caught": n, "total": m}``.
Run from a clean work tree (it edits files in place and puts them back).

Usage: ``python bench/mutants.py``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "airo_mission"
TESTS = ["tests/test_engine_triggers.py", "tests/test_telemetry_golden.py", "tests/test_control_laws.py",
         "tests/test_control_firmware.py"]

#: name -> (file, text, replacement)
MUTANTS: dict[str, tuple[str, str, str]] = {
    "tracking error 100x late": ("engine/steps/tbranch.py", "elif t - self._tracking_bad_since > TRACKING_GRACE_S:",
                                 "elif t - self._tracking_bad_since > TRACKING_GRACE_S * 100:"),
    "missed junction late": ("engine/steps/tbranch.py", "self.arm_m + self.params.search_m if self.search is None",
                             "self.arm_m + self.params.search_m + 0.01 if self.search is None"),
    "stall 2x late": ("engine/steps/base.py", "return t_s - self._t0 >= self.window_s - 1e-9",
                      "return t_s - self._t0 >= self.window_s * 2"),
    "attempt timeout late": ("engine/steps/tbranch.py", '''        if elapsed_s > self.params.timeout_s:
            return self.fail("attempt_timeout", f"{elapsed_s:.1f} s since the trigger"), self.drive_command
        if not self.bend:''', '''        if elapsed_s > self.params.timeout_s + 0.5:
            return self.fail("attempt_timeout", f"{elapsed_s:.1f} s since the trigger"), self.drive_command
        if not self.bend:'''),
    "joint overload off": ("engine/steps/tbranch.py", "if abs(ctx.tau3_nm) > self.traverse_torque_nm:",
                           "if abs(ctx.tau3_nm) > self.traverse_torque_nm * 100:"),
    "stale sensor late": ("engine/safety.py",
                          "elif self._fresh_at_s is not None and now_s - self._fresh_at_s > self.timeout_s + 1e-9:",
                          "elif self._fresh_at_s is not None and now_s - self._fresh_at_s > self.timeout_s + 0.1:"),
    "stuck psi1 3x late": ("engine/safety.py", "elif t_s - self._since1 >= self.stuck_s - 1e-9:",
                           "elif t_s - self._since1 >= self.stuck_s * 3:"),
    "stuck psi2 3x late": ("engine/safety.py", "elif t_s - self._since2 >= self.stuck_s - 1e-9:",
                           "elif t_s - self._since2 >= self.stuck_s * 3:"),
    "comm loss late": ("engine/safety.py", "if age_s > self.timeout_s + 1e-9:", "if age_s > self.timeout_s + 0.1:"),
    "RC filter bypassed": ("engine/runner.py", "tau3f = self.tau_filter.update(tau3) if math.isfinite(tau3) else tau3",
                           "tau3f = tau3"),
    "columns psi1/psi2 swapped": ("engine/runner.py", "p1,  # psi1_deg\n            p2,  # psi2_deg",
                                  "p2,  # psi1_deg\n            p1,  # psi2_deg"),
    "columns tau3d/theta3d swapped": ("engine/runner.py",
                                      "command.torque_nm,  # tau3d_nm\n            command.angle_deg,  # theta3d_deg",
                                      "command.angle_deg,  # tau3d_nm\n            command.torque_nm,  # theta3d_deg"),
    "columns odometry/speed swapped": ("engine/runner.py",
                                       "odo,  # odometry_m\n            frame.wheel_speed_mps,  # speed_mps",
                                       "frame.wheel_speed_mps,  # odometry_m\n            odo,  # speed_mps"),
    "columns theta3in/theta3 swapped": ("engine/runner.py", "theta3in,  # theta3in_deg\n            theta3,  # theta3_deg",
                                        "theta3,  # theta3in_deg\n            theta3in,  # theta3_deg"),
    "firmware torque error sign": ("backends/sim/firmware.py", "e = r1 * (theta3 + offset - th_in)",
                                   "e = r1 * (theta3 - offset - th_in)"),
}


def main() -> None:
    out: dict[str, str] = {}
    for name, (rel, text, replacement) in MUTANTS.items():
        path = PKG / rel
        original = path.read_text(encoding="utf-8")
        if text not in original:
            out[name] = "NOT APPLICABLE (line not found)"
            continue
        path.write_text(original.replace(text, replacement, 1), encoding="utf-8")
        try:
            done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *TESTS],
                                  cwd=ROOT, capture_output=True, text=True)
            out[name] = "caught" if done.returncode != 0 else "NOT caught"
        finally:
            path.write_text(original, encoding="utf-8")
    print(json.dumps({"mutants": out, "caught": sum(v == "caught" for v in out.values()), "total": len(out)},
                     indent=2))


if __name__ == "__main__":
    main()
