"""A run's frames for other tools: particle arrays (.npz), meshes (OBJ), a USD stage.

- npz: one compressed file, DIR/particles.npz, readable with numpy alone. Per frame
  (F frames, n particles): positions and velocities (F, n, 3) float32 [m, m/s], active
  (F, n) bool (False: an emitter's particle not yet out), time (F,) [s], frame (F,); rigid
  bodies' rigid_position (F, b, 3) [m] and rigid_rotation (F, b, 4) (w, x, y, z). Once:
  phase (n,) int32 (group id | flags, particles.py), group (n,) int32 (the id alone),
  inv_mass (n,) [1/kg], radius [m], dt [s], scene; the bodies as body_name, body_kind,
  body_start, body_count (body i is particles body_start[i]:+body_count[i]); the meshes'
  triangles (m, 3) (particle ids) with triangle_body (m,). Written when the export closes.
- obj: DIR/meshes/frame_00000.obj ... one file per frame, one object per body that has a
  surface (cloth and balloon triangles, less torn ones; rigid bodies' shapes at their poses)
  or a centre line (rods, chains: polylines). Blender imports a sequence with its "Stop
  motion OBJ" add-on, Houdini with a File SOP on frame_$F5.obj. Loose particles (sand,
  fluid) are in the npz and the USD stage, not here (fluid surfaces do not exist yet).
- usd: DIR/scene.usd, one stage (Y up, metres, 1/dt time codes per second) with
  time-sampled UsdGeom.Points (each particle body), UsdGeom.Mesh (surfaces) and
  UsdGeom.BasisCurves (rods); Blender, Houdini and Omniverse open it. Needs the usd extra
  (`pip install unified[usd]`, Pixar's usd-core).
"""
import importlib
from pathlib import Path

import numpy as np

from . import quaternion
from .particles import GROUP_MASK

FORMATS = ("npz", "obj", "usd")
DEFAULT_FORMATS = ("npz", "obj")


def parse_formats(formats):
    """'npz,obj' or ("npz", "obj") -> ('npz', 'obj'); ValueError naming a format it does
    not know."""
    text = formats if isinstance(formats, str) else ",".join(formats)
    formats = tuple(f.strip().lower() for f in text.split(",") if f.strip())
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise ValueError(f"export format {','.join(bad) or text!r}: expected some of "
                         f"{', '.join(FORMATS)}")
    return formats


def usd_available():
    """Whether usd-core's pxr.Usd imports here (the USD export needs it)."""
    try:
        importlib.import_module("pxr.Usd")
    except ImportError:
        return False
    return True


def _surfaces(world):
    """The cloth and balloon bodies."""
    return [h for h in world.bodies.values() if h.triangles is not None]


def _curves(world):
    return [h for h in world.bodies.values() if h.kind in ("rod", "chain") and h.count > 1]




class Exporter:
    """Writes `world`'s current state as one frame each time write() is called; close()
    (or leaving a `with` block, also on Ctrl-C or an error) finishes the files.

        with u.Exporter(world, "out/run", formats=("npz", "obj", "usd")) as ex:
            for _ in range(120):
                world.step()
                ex.write()
    """

    def __init__(self, world, folder, formats=DEFAULT_FORMATS):
        formats = parse_formats(formats)
        if "usd" in formats and not usd_available():
            raise ValueError("export format usd: needs Pixar's usd-core "
                             "(pip install 'unified[usd]')")
        self.world, self.formats = world, formats
        self.folder = Path(folder)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            if "obj" in formats:
                (self.folder / "meshes").mkdir(exist_ok=True)
        except OSError as e:
            raise ValueError(f"export folder {folder}: cannot create it ({e.strerror})") from None
        self.count = 0
        self._frames = {k: [] for k in ("positions", "velocities", "active", "time", "frame",
                                        "rigid_position", "rigid_rotation")}
        self._rigid = [h for h in world.bodies.values() if h.rigid_body is not None]
        self._stage = _UsdStage(world, self.folder / "scene.usd") if "usd" in formats else None
        self.closed = False

    def paths(self):
        """The files this export writes (the OBJ sequence as its folder)."""
        return [self.folder / p for p, f in (("particles.npz", "npz"), ("meshes", "obj"),
                                             ("scene.usd", "usd")) if f in self.formats]

    def write(self):
        w = self.world
        x, v = w.positions(), w.velocities()
        if "npz" in self.formats:
            f = self._frames
            f["positions"].append(x.astype(np.float32))
            f["velocities"].append(v.astype(np.float32))
            f["active"].append(self._active())
            f["time"].append(w.time)
            f["frame"].append(w.frame)
            if self._rigid:
                poses = w.rigid_transforms()
                f["rigid_position"].append([poses[h.name]["position"] for h in self._rigid])
                f["rigid_rotation"].append([poses[h.name]["rotation"] for h in self._rigid])
        if "obj" in self.formats:
            self._write_obj(self.folder / "meshes" / f"frame_{self.count:05d}.obj", x)
        if self._stage is not None:
            self._stage.add(x, self.count)
        self.count += 1

    def _active(self):
        active = np.ones(self.world.particles.count, dtype=bool)
        for h in self.world.bodies.values():
            if h.emitter is not None:
                active[h.start + h.emitter.emitted:h.start + h.count] = False
        return active

    def _write_obj(self, path, x):
        lines, base = [f"# unified {self.world.name}, frame {self.world.frame}, "
                       f"t = {self.world.time:.6f} s"], 1
        for h in _surfaces(self.world):
            lines.append(f"o {h.name}")
            lines += [f"v {p[0]:.6g} {p[1]:.6g} {p[2]:.6g}" for p in x[h.slice]]
            intact = h.triangles[h.intact_triangles()] - h.start
            lines += [f"f {a + base} {b + base} {c + base}" for a, b, c in intact]
            base += h.count
        for h, verts, tris in _rigid_surfaces(self.world):
            lines.append(f"o {h.name}")
            lines += [f"v {p[0]:.6g} {p[1]:.6g} {p[2]:.6g}" for p in verts]
            lines += [f"f {a + base} {b + base} {c + base}" for a, b, c in tris]
            base += len(verts)
        for h in _curves(self.world):
            lines.append(f"o {h.name}")
            lines += [f"v {p[0]:.6g} {p[1]:.6g} {p[2]:.6g}" for p in x[h.slice]]
            lines.append("l " + " ".join(str(base + k) for k in range(h.count)))
            base += h.count
        path.write_text("\n".join(lines) + "\n")

    def close(self):
        """Write the npz and save the USD stage (once; later calls do nothing)."""
        if self.closed:
            return
        self.closed = True
        if "npz" in self.formats:
            self._write_npz()
        if self._stage is not None:
            self._stage.save()

    def _write_npz(self):
        w, f = self.world, self._frames
        n = w.particles.count
        handles = list(w.bodies.values())
        phase = w.particles.phase.to_numpy()
        tris = [(h.triangles, np.full(len(h.triangles), i)) for i, h in enumerate(handles)
                if h.triangles is not None]
        data = dict(
            positions=np.asarray(f["positions"], np.float32).reshape(-1, n, 3),
            velocities=np.asarray(f["velocities"], np.float32).reshape(-1, n, 3),
            active=np.asarray(f["active"], bool).reshape(-1, n),
            time=np.asarray(f["time"], float), frame=np.asarray(f["frame"], np.int64),
            phase=phase.astype(np.int32), group=(phase & GROUP_MASK).astype(np.int32),
            inv_mass=w.particles.inv_mass.to_numpy(), radius=w.radius, dt=w.dt,
            scene=w.name, body_name=np.array([h.name for h in handles]),
            body_kind=np.array([h.kind for h in handles]),
            body_start=np.array([h.start for h in handles], np.int64),
            body_count=np.array([h.count for h in handles], np.int64),
            triangles=np.concatenate([t for t, _ in tris]).astype(np.int32) if tris
            else np.zeros((0, 3), np.int32),
            triangle_body=np.concatenate([b for _, b in tris]).astype(np.int32) if tris
            else np.zeros(0, np.int32))
        if self._rigid:
            data["rigid_name"] = np.array([h.name for h in self._rigid])
            data["rigid_position"] = np.asarray(f["rigid_position"], np.float32)
            data["rigid_rotation"] = np.asarray(f["rigid_rotation"], np.float32)
        path = self.folder / "particles.npz"
        tmp = path.with_name("particles.npz.part")
        with open(tmp, "wb") as out:
            np.savez_compressed(out, **data)
        tmp.replace(path)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _rigid_surfaces(world):
    """(handle, vertices at the body's pose, triangles) for rigid bodies with a shape."""
    handles = [h for h in world.bodies.values() if h.rigid_mesh is not None]
    if not handles:
        return []
    poses = world.rigid_transforms()
    out = []
    for h in handles:
        p = poses[h.name]
        R = quaternion.to_matrix(np.asarray(p["rotation"])[None])[0]
        out.append((h, p["position"] + h.rigid_mesh.vertices @ R.T, h.rigid_mesh.triangles))
    return out


class _UsdStage:
    """The USD side of an export: prims made at the first frame, a time sample per frame."""

    def __init__(self, world, path):
        from pxr import Usd, UsdGeom
        self.world, self.path = world, path
        self.stage = Usd.Stage.CreateNew(str(path))
        UsdGeom.SetStageUpAxis(self.stage, UsdGeom.Tokens.y)
        UsdGeom.SetStageMetersPerUnit(self.stage, 1.0)
        self.stage.SetTimeCodesPerSecond(1.0 / world.dt)
        root = UsdGeom.Xform.Define(self.stage, "/World")
        self.stage.SetDefaultPrim(root.GetPrim())
        self.prims = []         # (kind, prim, handle)
        names, curves = set(), _curves(world)
        for h in world.bodies.values():
            safe = "".join(c if c.isalnum() else "_" for c in h.name)
            if not safe or safe[0].isdigit():
                safe = "_" + safe
            while safe in names:
                safe += "_"
            names.add(safe)
            where = f"/World/{safe}"
            color = [tuple(float(c) for c in h.color)]
            if h.triangles is not None:
                prim = UsdGeom.Mesh.Define(self.stage, where)
                prim.CreateFaceVertexCountsAttr([3] * len(h.triangles))
                prim.CreateFaceVertexIndicesAttr((h.triangles - h.start).reshape(-1).tolist())
                kind = "mesh"
            elif h.rigid_mesh is not None:
                prim = UsdGeom.Mesh.Define(self.stage, where)
                prim.CreateFaceVertexCountsAttr([3] * len(h.rigid_mesh.triangles))
                prim.CreateFaceVertexIndicesAttr(h.rigid_mesh.triangles.reshape(-1).tolist())
                kind = "rigid"
            elif h in curves:
                prim = UsdGeom.BasisCurves.Define(self.stage, where)
                prim.CreateTypeAttr(UsdGeom.Tokens.linear)
                prim.CreateCurveVertexCountsAttr([h.count])
                kind = "curve"
            else:
                prim = UsdGeom.Points.Define(self.stage, where)
                kind = "points"
            if kind in ("curve", "points"):     # one width for all (an emitter's count grows)
                prim.CreateWidthsAttr([2 * (h.draw_radius or world.radius)])
                prim.SetWidthsInterpolation(UsdGeom.Tokens.constant)
            prim.CreateDisplayColorAttr(color)
            self.prims.append((kind, prim, h))

    def add(self, x, index):
        from pxr import Vt
        t = float(self.world.frame)
        rigid = {h.name: v for h, v, _ in _rigid_surfaces(self.world)}
        for kind, prim, h in self.prims:
            points = rigid[h.name] if kind == "rigid" else x[h.slice]
            if kind == "points" and h.emitter is not None:
                points = points[:h.emitter.emitted]
            attr = prim.GetPointsAttr() or prim.CreatePointsAttr()
            attr.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(points, np.float32)), t)
        if index == 0:
            self.stage.SetStartTimeCode(t)
        self.stage.SetEndTimeCode(t)

    def save(self):
        self.stage.GetRootLayer().Save()
