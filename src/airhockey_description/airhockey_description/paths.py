"""Where the description files live (inside the Python package, so they resolve the same from the
source tree, a symlink install or a regular install)."""

from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent / "models"
ARM_MJCF = MODELS_DIR / "iiwa14.xml"
