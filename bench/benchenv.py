"""bench/.venv for the Python scripts here: made and filled on first use."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / "bench" / ".venv"
PACKAGES = ["opencv-python-headless", "numpy", "scipy"]


def ensure_venv():
    """Re-executes the running script inside bench/.venv, creating it and installing
    opencv-python-headless, numpy and scipy into it when they are missing."""
    py = VENV / "bin" / "python"
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    if not py.exists():
        print(f"creating {VENV}", file=sys.stderr)
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    probe = subprocess.run([str(py), "-c", "import cv2, numpy, scipy"], capture_output=True)
    if probe.returncode != 0:
        print(f"installing {' '.join(PACKAGES)} into {VENV}", file=sys.stderr)
        subprocess.run([str(py), "-m", "pip", "install", "-q", *PACKAGES], check=True)
    os.execv(str(py), [str(py), *sys.argv])


def target_dir():
    """Cargo's target directory as cargo itself will use it."""
    return Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))


def lighthouse_exe():
    """The `lighthouse` binary of `cargo build --profile bench` (which cargo puts in release/).
    The scripts build with the bench profile so that the criterion benches, the examples and
    the binary share one build."""
    return target_dir() / "release" / "lighthouse"
