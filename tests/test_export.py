"""Export: what is written reads back as the world's own state (npz, OBJ, USD)."""
import numpy as np
import pytest

import unified as u
from unified import demos, quaternion
from unified.export import usd_available

from conftest import run_cli


@pytest.fixture(scope="module")
def showcase(tmp_path_factory):
    """The showcase (cloth, balloon, rigid boxes, a rope, sand, emitted water) exported for
    8 frames in every format."""
    folder = tmp_path_factory.mktemp("export")
    world = demos.build_scene(demos.find("unified")).build()
    world.step(52)         # the emitter has released part of its water
    formats = ("npz", "obj", "usd") if usd_available() else ("npz", "obj")
    paths = world.export(folder, frames=8, formats=formats)
    return world, folder, paths


def _read_obj(path):
    """{object name: (vertices (k, 3), faces (f, 3) 0-based in the object, lines)}."""
    objects, name, base, total = {}, None, 0, 0
    for line in path.read_text().splitlines():
        kind, *rest = line.split()
        if kind == "o":
            name, base = rest[0], total
            objects[name] = ([], [], [])
        elif kind == "v":
            objects[name][0].append([float(c) for c in rest])
            total += 1
        elif kind == "f":
            objects[name][1].append([int(c) - 1 - base for c in rest])
        elif kind == "l":
            objects[name][2].append([int(c) - 1 - base for c in rest])
    return {k: (np.array(v), np.array(f, dtype=int).reshape(-1, 3), lines)
            for k, (v, f, lines) in objects.items()}


def test_npz_holds_every_frame_and_the_last_is_the_world(showcase):
    world, folder, _ = showcase
    data = np.load(folder / "particles.npz")
    n = world.particles.count
    assert data["positions"].shape == data["velocities"].shape == (9, n, 3)
    assert data["positions"].dtype == np.float32
    assert data["frame"].tolist() == list(range(52, 61))
    assert np.array_equal(data["positions"][-1], world.positions())
    assert np.array_equal(data["velocities"][-1], world.velocities())
    assert np.allclose(data["time"], data["frame"] * world.dt)
    # the body table finds each body's particles; the group ids split them the same way
    for name, start, count in zip(data["body_name"], data["body_start"], data["body_count"]):
        assert np.array_equal(data["positions"][-1, start:start + count],
                              world.positions(str(name)))
        assert len(np.unique(data["group"][start:start + count])) == 1
    # the emitter's particles still waiting are marked inactive, the released ones active
    water = world.bodies["water"]
    out = data["active"][-1, water.slice]
    assert out.sum() == world.group("water.emitter").emitted and 0 < out.sum() < water.count
    assert data["active"][:, :water.start].all()
    assert data["rigid_position"].shape == (9, 2, 3)
    poses = world.rigid_transforms()
    for k, name in enumerate(data["rigid_name"]):
        assert np.allclose(data["rigid_position"][-1, k], poses[str(name)]["position"],
                           atol=1e-6)
        assert np.allclose(data["rigid_rotation"][-1, k], poses[str(name)]["rotation"],
                           atol=1e-6)
    tri = data["triangles"][data["triangle_body"] == list(data["body_name"]).index("hammock")]
    assert np.array_equal(tri, world.bodies["hammock"].triangles)


def test_obj_frames_hold_the_surfaces_rigid_shapes_and_rope(showcase):
    world, folder, _ = showcase
    files = sorted((folder / "meshes").glob("frame_*.obj"))
    assert len(files) == 9
    objects = _read_obj(files[-1])
    x = world.positions()
    hammock = world.bodies["hammock"]
    v, f, _ = objects["hammock"]
    assert np.allclose(v, x[hammock.slice], atol=1e-5)
    assert np.array_equal(f, hammock.triangles - hammock.start)
    pose = world.rigid_transforms()["box0"]
    mesh = world.bodies["box0"].rigid_mesh
    R = quaternion.to_matrix(np.asarray(pose["rotation"])[None])[0]
    v, f, _ = objects["box0"]
    assert np.allclose(v, pose["position"] + mesh.vertices @ R.T, atol=1e-5)
    assert len(f) == len(mesh.triangles)
    v, _, lines = objects["rope"]
    assert lines == [list(range(world.bodies["rope"].count))]
    assert np.allclose(v, x[world.bodies["rope"].slice], atol=1e-5)
    assert "sand" not in objects and "water" not in objects     # points: npz and USD


def test_obj_leaves_out_torn_triangles(tmp_path):
    # a weaker skin, so it tears within a few frames
    world = demos.build_scene(demos.find("balloon_burst"), tear_strain=0.08).build()
    world.step(16)
    torn = world.group("balloon.tearing").torn
    assert torn > 0
    world.export(tmp_path, formats=("obj",))
    _, faces, _ = _read_obj(tmp_path / "meshes" / "frame_00000.obj")["balloon"]
    whole = len(world.bodies["balloon"].triangles)
    # each torn edge takes out the one or two triangles beside it
    assert whole - 2 * torn <= len(faces) <= whole - torn / 2


@pytest.mark.skipif(not usd_available(), reason="usd-core (the usd extra) is not installed")
def test_usd_stage_has_time_sampled_points_meshes_and_curves(showcase):
    from pxr import Usd, UsdGeom
    world, folder, _ = showcase
    stage = Usd.Stage.Open(str(folder / "scene.usd"))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert stage.GetTimeCodesPerSecond() == pytest.approx(60.0)
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (52, 60)
    x = world.positions()
    hammock = UsdGeom.Mesh(stage.GetPrimAtPath("/World/hammock"))
    assert np.array_equal(np.array(hammock.GetPointsAttr().Get(60)),
                          x[world.bodies["hammock"].slice])
    assert len(hammock.GetFaceVertexCountsAttr().Get()) == len(world.bodies["hammock"].triangles)
    sand = UsdGeom.Points(stage.GetPrimAtPath("/World/sand"))
    assert np.array_equal(np.array(sand.GetPointsAttr().Get(56)),
                          np.load(folder / "particles.npz")["positions"][4,
                                                                         world.bodies["sand"].slice])
    water = UsdGeom.Points(stage.GetPrimAtPath("/World/water"))
    assert len(water.GetPointsAttr().Get(60)) == world.group("water.emitter").emitted
    rope = UsdGeom.BasisCurves(stage.GetPrimAtPath("/World/rope"))
    assert list(rope.GetCurveVertexCountsAttr().Get()) == [world.bodies["rope"].count]
    box = UsdGeom.Mesh(stage.GetPrimAtPath("/World/box1"))
    assert np.allclose(np.array(box.GetPointsAttr().Get(60)).mean(axis=0),
                       world.bodies["box1"].rigid_mesh.vertices.mean(axis=0) +
                       world.rigid_transforms()["box1"]["position"], atol=2e-3)


def test_bad_export_settings_get_one_line(tmp_path):
    (tmp_path / "file").write_text("x")
    for args, says in [(("--export", tmp_path / "e", "--export-formats", "npz,fbx"), "fbx"),
                       (("--export", tmp_path / "file"), "is a file")]:
        r = run_cli("run", "chain", "--no-render", "--frames", 1, *args)
        assert r.returncode == 2 and says in r.stderr and len(r.stderr.splitlines()) == 1, \
            r.stderr
    world = demos.build_scene(demos.find("chain")).build()
    with pytest.raises(ValueError, match="expected some of npz, obj, usd"):
        u.Exporter(world, tmp_path / "x", formats=("ply",))
