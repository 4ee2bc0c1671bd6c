"""Regenerate the meshes in assets/ (python assets/make_assets.py)."""
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from unified import geometry  # noqa: E402

geometry.save_obj(HERE / "icosphere2.obj", geometry.icosphere(2, 0.2))        # a balloon
geometry.save_obj(HERE / "sheet_16x11.obj", geometry.grid((0.6, 0.4), (16, 11)))  # a cloth
geometry.save_obj(HERE / "torus.obj", geometry.torus(0.12, 0.05, 24, 12))     # a rigid ring
geometry.save_obj(HERE / "capsule.obj", geometry.capsule_mesh(0.05, 0.12, 12, 4))  # a rigid pill
