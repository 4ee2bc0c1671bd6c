"""A plain (non-editable) install ships the demos and their meshes: `unified list` and
`unified run` must not depend on running from a clone."""
import shutil
import subprocess
import sys

import pytest

from conftest import ROOT, run_python


def test_the_package_ships_every_demo_and_mesh_and_finds_them_installed(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    for folder in ("unified", "demos", "assets"):
        shutil.copytree(ROOT / folder, src / folder,
                        ignore=shutil.ignore_patterns("__pycache__"))
    # build_py lays out the package exactly as a wheel holds it (no `wheel` package needed).
    site = tmp_path / "site"
    out = subprocess.run([sys.executable, "-c", "from setuptools import setup; setup()",
                          "-q", "build_py", "--build-lib", str(site)],
                         cwd=src, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    names = {p.relative_to(site).as_posix() for p in site.rglob("*") if p.is_file()}
    demos = sorted(p.name for p in (ROOT / "demos").glob("*.py"))
    meshes = sorted(p.name for p in (ROOT / "assets").glob("*.obj"))
    assert demos and meshes
    assert {f"unified/scenes/{n}" for n in demos} <= names, sorted(names)
    assert {f"unified/assets/{n}" for n in meshes} <= names, sorted(names)
    # Installed where no clone is around, the package lists its own demos.
    code = (f"import sys; sys.path.insert(0, {str(site)!r}); from unified import demos; "
            f"print(demos.DEMO_DIR); print(len(demos.available())); "
            f"print(sorted(p.name for p in demos.ASSET_DIR.glob('*.obj')))")
    got = run_python(code)
    assert got.returncode == 0, got.stderr
    folder, count, found = got.stdout.strip().splitlines()[-3:]
    assert folder == str(site / "unified" / "scenes") and int(count) == len(demos)
    assert found == str(meshes)


@pytest.mark.slow
def test_a_first_compile_on_a_fresh_machine_prints_no_taichi_warning(tmp_path):
    """On a fresh machine (an empty offline cache) every kernel is compiled on first use, and
    Taichi's compile warnings would reach the user's terminal: a cloth and a rigid box (the
    contacts' mass-splitting count with rigid bodies) printed "Assign may lose precision"
    eight times, the showcase twelve."""
    code = ("import unified as u\n"
            "u.init()\n"
            "scene = u.Scene(radius=0.02, substeps=2)\n"
            "scene.add_cloth(size=(0.2, 0.2), resolution=(6, 6), origin=(-0.1, 0.3, -0.1))\n"
            "scene.add_rigid(u.Box((0.08, 0.08, 0.08)), (0, 0.1, 0))\n"
            "scene.add_plane()\n"
            "scene.build().step()\n")
    out = run_python(code, env={"TI_OFFLINE_CACHE_FILE_PATH": str(tmp_path)})
    assert out.returncode == 0, out.stderr
    assert any(tmp_path.iterdir()), "the kernels were not compiled into the empty cache"
    assert "Warning" not in out.stderr, out.stderr
