"""Collision model of an arm and its surroundings: self-collision and obstacles (coal, via Pinocchio).

Model layer: what the planners (:mod:`pnskit.plan`) and the local collision-avoidance
rows (:class:`pnskit.avoidance.CollisionAvoidance`) ask of the geometry.

* The arm's bodies are its URDF's ``<collision>`` elements (``pinocchio.buildGeomFromUrdf``; a
  ``package://pkg/…`` mesh is looked for under the URDF's ancestor directories, :func:`urdf_package_dirs`);
  an arm from example-robot-data by name uses that package's collision model. The bundled arm's
  bodies are its visual cylinders grown by 1 cm (``tools/make_urdf.py``).
* Self-collision pairs: every pair of bodies on joints that are neither equal nor
  parent and child (adjacent links touch at their joint by construction), minus the pairs
  an SRDF disables (``<disable_collisions>``; the bundled arm ships ``rtr6.srdf``, a URDF
  ``arm.urdf`` is paired with an ``arm.srdf`` beside it), minus ``allowed_pairs``.
* Obstacles (:class:`Obstacle`: box, sphere, cylinder, mesh; world coordinates) are checked
  against every body that moves (bodies fixed to the world are not: their state never changes,
  and an obstacle that intersects one is refused).

Distances are coal's: the signed distance between two convex bodies (negative when they
penetrate; for meshes, 0 on contact), with the witness points ``p₁`` on body 1 and ``p₂`` on
body 2 and the unit normal ``n`` from body 1 to body 2. Its rate of change is

    ḋ = nᵀ (v(p₂) − v(p₁)),   v(p) = (J_lin,j − [p − o_j]_× J_ang,j) q̇,

with ``J_j`` the Jacobian of the joint ``j`` carrying the body (world-aligned axes at the
joint origin ``o_j``) — the witness points are held fixed on their bodies, as in mink's
``CollisionAvoidanceLimit`` (exact where the witness points vary smoothly: between smooth
convex bodies; tests compare it with central differences of the distance).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import InputError, ModelError
from .validation import as_vector

__all__ = ["Obstacle", "as_obstacles", "CollisionModel", "PairDistance", "collision_model", "DISTANCE_TOLERANCE",
           "urdf_package_dirs"]

#: [m] GJK/EPA tolerance of the distance queries (coal's default is 1e-6).
DISTANCE_TOLERANCE = 1e-10


def _placement(position, rotation) -> pin.SE3:
    """The obstacle's placement from ``position`` (3,) [m] and ``rotation`` (3 × 3, default identity),
    or from ``position`` given as a whole placement (a ``pinocchio.SE3`` or a 4 × 4 homogeneous matrix)."""
    if isinstance(position, pin.SE3) or np.shape(position) == (4, 4):
        if rotation is not None:
            raise InputError("give the rotation inside the placement or as rotation=, not both")
        M = position.homogeneous if isinstance(position, pin.SE3) else np.asarray(position, dtype=float)
        if not np.allclose(M[3], (0.0, 0.0, 0.0, 1.0)):
            raise InputError("a 4 × 4 placement must be homogeneous (last row 0 0 0 1)")
        position, rotation = M[:3, 3], M[:3, :3]
    p = as_vector(position, 3, "position")
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    if R.shape != (3, 3) or not np.isfinite(R).all():
        raise InputError(f"rotation must be a finite 3 × 3 matrix, got shape {R.shape}")
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise InputError("rotation must be a rotation matrix (orthonormal, det +1)")
    return pin.SE3(R, p)


def _positive(value: float, name: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"{name} must be a positive finite length [m], got {value!r}")
    return v


#: Obstacle kinds and the number of values of their ``size``.
OBSTACLE_SIZES = {"box": 3, "sphere": 1, "cylinder": 2, "mesh": 3}
_SIZE_WORDS = {"box": "three edge lengths (x, y, z)", "sphere": "(radius,)", "cylinder": "(radius, length)",
               "mesh": "a scale (sx, sy, sz)"}


@dataclass(frozen=True)
class Obstacle:
    """A fixed body in world coordinates: build one with :meth:`box`, :meth:`sphere`,
    :meth:`cylinder` or :meth:`mesh` (or the constructor; every way is validated).

    Attributes:
        kind: ``"box"``, ``"sphere"``, ``"cylinder"`` or ``"mesh"``.
        name: unique name in a :class:`CollisionModel` (``obstacle_<i>`` if empty).
        placement: world placement of the body's centre (cylinders along their local z).
        size: box edge lengths (3,) [m]; sphere ``(radius,)``; cylinder ``(radius, length)``;
            mesh ``(sx, sy, sz)`` scale; every value positive and finite.
        vertices, triangles: a mesh's (V, 3) vertices [m] (before scale) and (T, 3) indices.

    Raises:
        InputError: an unknown kind, a size of the wrong length or not positive, a placement that
            is not a finite ``pinocchio.SE3``, a mesh without valid vertices and triangles.
    """

    kind: str
    size: tuple[float, ...]
    placement: pin.SE3 = field(default_factory=pin.SE3.Identity)
    name: str = ""
    vertices: np.ndarray | None = None
    triangles: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.kind not in OBSTACLE_SIZES:
            raise InputError(f"unknown obstacle kind {self.kind!r}; valid: {', '.join(OBSTACLE_SIZES)}")
        what = f"{self.kind} size"
        try:
            size = tuple(float(x) for x in np.atleast_1d(np.asarray(self.size, dtype=float)))
        except (TypeError, ValueError):
            raise InputError(f"{what} must be numbers, got {self.size!r}") from None
        if len(size) != OBSTACLE_SIZES[self.kind]:
            raise InputError(f"{what} must be {_SIZE_WORDS[self.kind]} [m], got {self.size!r}")
        object.__setattr__(self, "size", tuple(_positive(x, what) for x in size))
        if not isinstance(self.placement, pin.SE3) or not np.isfinite(self.placement.homogeneous).all():
            raise InputError(f"obstacle placement must be a finite pinocchio.SE3, got {self.placement!r}")
        if not isinstance(self.name, str):
            raise InputError(f"obstacle name must be a str, got {self.name!r}")
        if self.kind == "mesh":
            V, T = _mesh_arrays(self.vertices, self.triangles)
            object.__setattr__(self, "vertices", V)
            object.__setattr__(self, "triangles", T)
        elif self.vertices is not None or self.triangles is not None:
            raise InputError(f"a {self.kind} has no vertices or triangles (only a mesh)")

    @classmethod
    def box(cls, size: Sequence[float], position: Sequence[float] | pin.SE3, rotation=None, name: str = "") -> Obstacle:
        """A box of edge lengths ``size`` (3,) [m] centred at ``position`` [m] (or placed by a
        ``pinocchio.SE3`` / 4 × 4 matrix given as ``position``), its edges along ``rotation``'s axes."""
        return cls("box", tuple(as_vector(size, 3, "size")), _placement(position, rotation), name)

    @classmethod
    def sphere(cls, radius: float, position: Sequence[float] | pin.SE3, name: str = "") -> Obstacle:
        """A sphere of ``radius`` [m] centred at ``position`` [m] (or at a placement's origin)."""
        return cls("sphere", (_positive(radius, "radius"),), _placement(position, None), name)

    @classmethod
    def cylinder(cls, radius: float, length: float, position: Sequence[float] | pin.SE3, rotation=None,
                 name: str = "") -> Obstacle:
        """A cylinder of ``radius`` and ``length`` [m] along its local z, centred at ``position``
        (or placed by a ``pinocchio.SE3`` / 4 × 4 matrix)."""
        return cls("cylinder", (_positive(radius, "radius"), _positive(length, "length")),
                   _placement(position, rotation), name)

    @classmethod
    def mesh(cls, vertices=None, triangles=None, *, path: str | Path | None = None,
             position: Sequence[float] = (0.0, 0.0, 0.0), rotation=None, scale: Sequence[float] = (1, 1, 1),
             name: str = "") -> Obstacle:
        """A triangle mesh: ``vertices`` (V, 3) [m] and ``triangles`` (T, 3), or a mesh file
        (``path``, or the file's name as the first argument: STL, OBJ, DAE, … read by coal/assimp),
        scaled by ``scale`` and placed."""
        sc = tuple(_positive(x, "scale") for x in as_vector(scale, 3, "scale"))
        if isinstance(vertices, (str, Path)) and path is None and triangles is None:
            vertices, path = None, vertices  # Obstacle.mesh("part.stl", ...): the file's name, not vertices
        if path is not None:
            if vertices is not None or triangles is not None:
                raise InputError("give either path= or vertices and triangles, not both")
            vertices, triangles = _read_mesh(Path(path))
        elif vertices is None or triangles is None:
            raise InputError("a mesh needs vertices (V, 3) and triangles (T, 3), or path=")
        return cls("mesh", sc, _placement(position, rotation), name, vertices, triangles)

    def geometry(self):
        """The coal collision geometry (in the body's own frame)."""
        import coal

        if self.kind == "box":
            return coal.Box(*self.size)
        if self.kind == "sphere":
            return coal.Sphere(self.size[0])
        if self.kind == "cylinder":
            return coal.Cylinder(self.size[0], self.size[1])
        bvh = coal.BVHModelOBBRSS()
        assert self.vertices is not None and self.triangles is not None  # a mesh always has them
        V = self.vertices * np.asarray(self.size)
        bvh.beginModel(len(self.triangles), len(V))
        for a, b, c in self.triangles:
            bvh.addTriangle(V[a], V[b], V[c])
        bvh.endModel()
        return bvh

    def to_dict(self) -> dict:
        """Plain data (for :meth:`from_dict`, JSON and ``.npz`` files)."""
        out = {"kind": self.kind, "size": list(self.size), "name": self.name,
               "position": self.placement.translation.tolist(), "rotation": self.placement.rotation.tolist()}
        if self.kind == "mesh":
            out["vertices"] = self.vertices.tolist() if self.vertices is not None else []
            out["triangles"] = self.triangles.tolist() if self.triangles is not None else []
        return out

    @classmethod
    def from_dict(cls, d: dict) -> Obstacle:
        """The inverse of :meth:`to_dict` (InputError naming what is missing or wrong)."""
        try:
            kind = d["kind"]
            size, position = d["size"], d["position"]
        except (KeyError, TypeError) as exc:
            raise InputError(f"an obstacle needs kind, size and position; got {d!r}") from exc
        rotation, name = d.get("rotation"), str(d.get("name", ""))
        if kind == "box":
            return cls.box(size, position, rotation, name)
        if kind == "sphere":
            return cls.sphere(size[0], position, name)
        if kind == "cylinder":
            return cls.cylinder(size[0], size[1], position, rotation, name)
        if kind == "mesh":
            return cls.mesh(d.get("vertices"), d.get("triangles"), position=position, rotation=rotation,
                            scale=size, name=name)
        raise InputError(f"unknown obstacle kind {kind!r}; valid: box, sphere, cylinder, mesh")


def _mesh_arrays(vertices, triangles) -> tuple[np.ndarray, np.ndarray]:
    """A mesh's vertices (V ≥ 3, 3) float and triangles (T ≥ 1, 3) int, copied; InputError otherwise."""
    if vertices is None or triangles is None:
        raise InputError("a mesh needs vertices (V, 3) and triangles (T, 3)")
    try:
        V = np.array(vertices, dtype=float)
        T = np.array(triangles)
    except (TypeError, ValueError):
        raise InputError("mesh vertices and triangles must be numeric arrays") from None
    if V.ndim != 2 or V.shape[1] != 3 or len(V) < 3 or not np.isfinite(V).all():
        raise InputError(f"mesh vertices must be a finite (V ≥ 3, 3) array, got shape {V.shape}")
    if (T.ndim != 2 or T.shape[1] != 3 or len(T) < 1 or not np.issubdtype(T.dtype, np.number)
            or not np.array_equal(T, np.round(T)) or T.min() < 0 or T.max() >= len(V)):
        raise InputError(f"mesh triangles must be (T ≥ 1, 3) integer indices into the {len(V)} vertices")
    return V, T.astype(int)


def as_obstacles(obstacles: Obstacle | Iterable[Obstacle] | None) -> tuple[Obstacle, ...]:
    """The obstacles of a planner or checker argument: one :class:`Obstacle`, or a list (any iterable)
    of them, or ``None`` (none). InputError naming what else was given."""
    if obstacles is None:
        return ()
    if isinstance(obstacles, Obstacle):
        return (obstacles,)
    if isinstance(obstacles, (str, bytes, dict)) or not isinstance(obstacles, Iterable):
        raise InputError(f"obstacles must be a list of Obstacle (or one Obstacle), got a {type(obstacles).__name__}")
    out = tuple(obstacles)
    for i, ob in enumerate(out):
        if not isinstance(ob, Obstacle):
            raise InputError(f"obstacles must be a list of Obstacle: obstacles[{i}] is a {type(ob).__name__} "
                             "(Obstacle.box / sphere / cylinder / mesh)")
    return out


def _read_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a mesh file, through coal's loader (assimp)."""
    import coal

    if not path.is_file():
        raise InputError(f"mesh file not found: {path}")
    try:
        bvh = coal.MeshLoader().load(str(path), np.ones(3))
    except Exception as exc:  # coal/assimp raise RuntimeError (or worse) on a file they cannot read
        raise InputError(f"cannot read mesh {path}: {exc}") from None
    V = np.array([bvh.vertex(i) for i in range(bvh.num_vertices)], dtype=float)  # vertices(i) is deprecated
    T = np.array([[t[0], t[1], t[2]] for t in (bvh.tri_indices(i) for i in range(bvh.num_tris))], dtype=int)
    return V, T


@dataclass(frozen=True)
class PairDistance:
    """The distance of one collision pair at one configuration (module doc).

    Attributes:
        pair: index of the pair in ``CollisionModel.pairs``.
        distance: signed distance [m] (negative: penetration).
        p1, p2: witness points on body 1 and body 2, world [m].
        normal: unit normal from body 1 to body 2, world.
    """

    pair: int
    distance: float
    p1: np.ndarray
    p2: np.ndarray
    normal: np.ndarray


class CollisionModel:
    """The arm's collision bodies, its checked pairs and the obstacles (module doc).

    Args:
        arm: the arm.
        obstacles: :class:`Obstacle` objects in world coordinates (or one; :func:`as_obstacles`).
        self_collision: check the arm's bodies against each other.
        allowed_pairs: extra link (or body) name pairs never to check, e.g. ``[("link5", "link7")]``.
        srdf: an SRDF whose ``<disable_collisions>`` apply; default: the one beside the URDF
            (``arm.srdf`` for ``arm.urdf``) if it exists.
        geometry_model: the arm's ``pinocchio.GeometryModel`` to use instead of its URDF's.

    Attributes:
        names: every body name (arm bodies, then obstacles).

    Not thread-safe (one Pinocchio data per model); use one per thread.

    Raises:
        ModelError: the arm has no collision geometry (and no ``geometry_model``).
        InputError: an obstacle intersects a body fixed to the world, duplicate obstacle names,
            an unknown name in ``allowed_pairs``.
    """

    def __init__(self, arm, obstacles: Obstacle | Iterable[Obstacle] = (), *, self_collision: bool = True,
                 allowed_pairs: Iterable[tuple[str, str]] = (), srdf: str | Path | None = None,
                 geometry_model=None) -> None:
        self.arm = arm
        self.model = arm.model
        self._data = None  # Pinocchio's Data of the arm's model, at its first use (data)
        self.obstacles: tuple[Obstacle, ...] = tuple(self._named(obstacles))
        if geometry_model is None:  # the arm's bodies and self-collision pairs: once per arm (_arm_bodies)
            base, self_pairs, body_joint, arm_names = _arm_bodies(arm, srdf, allowed_pairs, self_collision)
        else:
            base, self_pairs, body_joint, arm_names = _bodies(arm, geometry_model.copy(), srdf, allowed_pairs,
                                                              self_collision)
        gm = base.copy()  # the arm's bodies with the self-collision pairs; the obstacles are added to a copy
        self.n_arm = gm.ngeoms
        for ob in self.obstacles:
            go = pin.GeometryObject(ob.name, 0, 0, pin.SE3(ob.placement), ob.geometry())
            gm.addGeometryObject(go)
        pairs = list(self_pairs)
        self._fixed = [i for i in range(self.n_arm) if body_joint[i] == 0]
        moving = [i for i in range(self.n_arm) if body_joint[i] != 0]
        for k in range(len(self.obstacles)):
            o = self.n_arm + k
            pairs.extend((i, o) for i in moving)
        self._gm = gm
        # the obstacle pairs enter the GeometryModel at its first use (geometry_model): ~1.5 µs a pair, and
        # the compiled sphere checks (pnskit.plan.sphere_model) read the bodies and _pair_index only
        self._pending = len(self_pairs)
        self._geometry_data = None  # built at the first coal query (geometry_data): ~2.5 µs a pair
        self._tolerances_set = False  # the distance queries' tolerances: at the first one (_distance_ready)
        self.names: tuple[str, ...] = arm_names + tuple(o.name for o in self.obstacles)
        self._pair_index = pairs
        # the arm's cached bodies (one object per arm and SRDF, _arm_bodies), None for a given geometry_model:
        # what per-arm caches of derived data (pnskit.plan.sphere_model) may key on
        self._arm_token = self_pairs if geometry_model is None else None
        self._pair_names: tuple[tuple[str, str], ...] | None = None  # pairs, at its first read
        self._joint = list(body_joint) + [0] * len(self.obstacles)
        self._check_fixed_bodies()

    @property
    def data(self):
        """Pinocchio's ``Data`` of the arm's model for this collision model's queries (built at the first
        use: the compiled sphere checks need it only for the pairs near contact)."""
        if self._data is None:
            self._data = self.model.createData()
        return self._data

    @property
    def geometry_model(self):
        """Pinocchio's ``GeometryModel``: the arm's bodies, then the obstacles, with every checked pair
        (:attr:`pairs`' order; the obstacle pairs added at the first read)."""
        if self._pending < len(self._pair_index):
            for i, j in self._pair_index[self._pending:]:
                self._gm.addCollisionPair(pin.CollisionPair(i, j))
            self._pending = len(self._pair_index)
        return self._gm

    @property
    def geometry_objects(self):
        """The ``GeometryObject`` list of :attr:`geometry_model` (the arm's bodies, then the obstacles),
        without adding the pending collision pairs."""
        return self._gm.geometryObjects

    @property
    def pairs(self) -> tuple[tuple[str, str], ...]:
        """``(name_1, name_2)`` per checked pair (arm body names are the URDF's ``link_k``)."""
        if self._pair_names is None:
            names = self.names
            self._pair_names = tuple((names[i], names[j]) for i, j in self._pair_index)
        return self._pair_names

    @property
    def geometry_data(self):
        """Pinocchio's ``GeometryData`` of ``geometry_model`` (coal's requests and results, one per pair),
        built at its first use: the compiled sphere checks (:mod:`pnskit.plan.sphere_model`) ask coal only
        about pairs near contact, and a scene whose pairs never come near skips its cost (~5 ms for an MBM
        scene's 1,900 pairs)."""
        if self._geometry_data is None:
            self._geometry_data = self.geometry_model.createData()
        return self._geometry_data

    # ----------------------------------------------------------------- build
    @staticmethod
    def _named(obstacles: Obstacle | Iterable[Obstacle]) -> list[Obstacle]:
        out: list[Obstacle] = []
        seen: set[str] = set()
        for i, ob in enumerate(as_obstacles(obstacles)):
            name = ob.name or f"obstacle_{i}"
            if name in seen:
                raise InputError(f"two obstacles are named {name!r}; names must be unique")
            seen.add(name)
            out.append(ob if ob.name else Obstacle(ob.kind, ob.size, ob.placement, name, ob.vertices, ob.triangles))
        return out

    @staticmethod
    def _disabled(arm, srdf, allowed_pairs, links: list[str], bodies: list[str]) -> set[frozenset[str]]:
        known = set(links) | set(bodies)
        out: set[frozenset[str]] = set()
        for pair in allowed_pairs:
            a, b = pair
            for n in (a, b):
                if n not in known:
                    raise InputError(f"allowed_pairs names {n!r}, not a link or body of the arm; "
                                     f"valid: {', '.join(sorted(known))}")
            out.add(frozenset((a, b)))
        path = Path(srdf) if srdf is not None else _srdf_beside(arm)
        if path is not None:
            out |= read_srdf_disabled(path)
        return out

    def _check_fixed_bodies(self) -> None:
        """An obstacle intersecting a body fixed to the world makes every configuration invalid."""
        if not self.obstacles or not self._fixed:
            return
        import coal

        bodies = self.geometry_objects
        # both on joint 0 (the world, identity): their placements are their world poses (oMg), at any q
        for i in self._fixed:
            for k, ob in enumerate(self.obstacles):
                o = self.n_arm + k
                req, res = coal.DistanceRequest(), coal.DistanceResult()
                d = coal.distance(bodies[i].geometry, bodies[i].placement, bodies[o].geometry, bodies[o].placement,
                                  req, res)
                if d <= 0:
                    raise InputError(f"obstacle {ob.name!r} intersects {self.names[i]!r}, a body fixed to the "
                                     "world: every configuration would be in collision")

    def _distance_ready(self) -> None:
        """Before a distance query: GJK and EPA to 1e-10 m (the default 1e-6 makes central differences of d,
        the tests' oracle, and the gradient of the avoidance rows disagree by up to ~0.5 on flat faces); set
        once, at the first distance query (the collision queries do not use them)."""
        if not self._tolerances_set:
            for req in self.geometry_data.distanceRequests:
                req.gjk_tolerance = DISTANCE_TOLERANCE
                req.epa_tolerance = DISTANCE_TOLERANCE
            self._tolerances_set = True

    # --------------------------------------------------------------- queries
    def __len__(self) -> int:
        return len(self._pair_index)

    def __repr__(self) -> str:
        return (f"CollisionModel({self.n_arm} arm bodies, {len(self.obstacles)} obstacles, "
                f"{len(self)} pairs)")

    def _place(self, q: np.ndarray) -> None:
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.geometry_model, self.geometry_data)

    def in_collision(self, q, clearance: float = 0.0) -> bool:
        """Whether any checked pair is closer than ``clearance`` [m] (0: touching or penetrating).

        Uses coal's collision query with ``security_margin = clearance`` (stops at the first hit);
        ``q`` is not validated (the planners' hot path; pass a float (nq,) array)."""
        if not self._pair_index:
            return False
        self._set_margin(clearance)
        return bool(pin.computeCollisions(self.model, self.data, self.geometry_model, self.geometry_data, q, True))

    def _set_margin(self, clearance: float) -> None:
        if getattr(self, "_margin", None) != clearance:
            for req in self.geometry_data.collisionRequests:
                req.security_margin = float(clearance)
            self._margin = clearance

    def distances(self, q) -> np.ndarray:
        """Signed distance [m] of every checked pair at ``q`` (:attr:`pairs` order), (P,)."""
        q = self.arm.check_q(q)
        if not self._pair_index:
            return np.zeros(0)
        self._distance_ready()
        pin.computeDistances(self.model, self.data, self.geometry_model, self.geometry_data, q)
        return np.array([r.min_distance for r in self.geometry_data.distanceResults])

    def min_distance(self, q) -> tuple[float, int]:
        """``(d, pair index)`` of the closest pair at ``q`` (``(inf, -1)`` without pairs)."""
        d = self.distances(q)
        if d.size == 0:
            return math.inf, -1
        k = int(np.argmin(d))
        return float(d[k]), k

    def witnesses(self, q, below: float = math.inf) -> list[PairDistance]:
        """Distance, witness points and normal of every pair closer than ``below`` [m] at ``q``.

        With a finite ``below`` a collision query with that security margin selects the pairs
        first (a broad phase), and only they get the (costlier) distance query."""
        q = self.arm.check_q(q)
        if not self._pair_index:
            return []
        gm, gd = self.geometry_model, self.geometry_data
        self._distance_ready()
        if math.isfinite(below):
            self._set_margin(below)
            pin.computeCollisions(self.model, self.data, gm, gd, q, False)
            near = [k for k, r in enumerate(gd.collisionResults) if r.isCollision()]
            for k in near:
                pin.computeDistance(gm, gd, k)
        else:
            pin.computeDistances(self.model, self.data, gm, gd, q)
            near = list(range(len(self._pair_index)))
        out = []
        for k in near:
            r = gd.distanceResults[k]
            if r.min_distance < below:
                out.append(PairDistance(k, float(r.min_distance), np.array(r.getNearestPoint1()),
                                        np.array(r.getNearestPoint2()), _unit(np.array(r.normal))))
        return out

    def distance_gradients(self, q, below: float = math.inf) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(pair indices (k,), d (k,) [m], ∇d (k, nq))`` for the pairs closer than ``below``.

        ``∇d`` is the module doc's ``nᵀ (J_p₂ − J_p₁)``, so ``ḋ = ∇d · q̇`` to first order."""
        q = self.arm.check_q(q)
        found = self.witnesses(q, below)
        if not found:
            return np.zeros(0, dtype=int), np.zeros(0), np.zeros((0, self.arm.nq))
        pin.computeJointJacobians(self.model, self.data, q)
        G = np.empty((len(found), self.arm.nq))
        for row, w in enumerate(found):
            i, j = self._pair_index[w.pair]
            G[row] = w.normal @ (self._point_jacobian(j, w.p2) - self._point_jacobian(i, w.p1))
        return np.array([w.pair for w in found]), np.array([w.distance for w in found]), G

    def _point_jacobian(self, body: int, p: np.ndarray) -> np.ndarray:
        """Linear Jacobian (3, nq) of the world point ``p`` fixed to ``body`` (zero for the world)."""
        joint = self._joint[body]
        if joint == 0:
            return np.zeros((3, self.arm.nq))
        Jj = pin.getJointJacobian(self.model, self.data, joint, pin.LOCAL_WORLD_ALIGNED).reshape(6, -1)
        r = p - self.data.oMi[joint].translation
        return Jj[:3] - _skew(r) @ Jj[3:]

    def body_placements(self, q) -> list[pin.SE3]:
        """World placement of every body (arm bodies, then obstacles) at ``q``."""
        self._place(self.arm.check_q(q))
        return [pin.SE3(M) for M in self.geometry_data.oMg]


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def read_srdf_disabled(path: Path) -> set[frozenset[str]]:
    """The ``<disable_collisions link1= link2=>`` pairs of an SRDF file."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(str(path)).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InputError(f"cannot read SRDF {path}: {exc}") from None
    out = set()
    for el in root.iter("disable_collisions"):
        a, b = el.get("link1"), el.get("link2")
        if a and b:
            out.add(frozenset((a, b)))
    return out


def _srdf_beside(arm) -> Path | None:
    src = getattr(arm, "source", None) or ""
    if src.startswith("example-robot-data:"):
        return None  # example-robot-data's model already has its SRDF applied
    path = Path(src).with_suffix(".srdf") if src else None
    return path if path is not None and path.is_file() else None


#: Per arm: ``{key: (geometry model with its self-collision pairs, the pairs, each body's joint, their names)}``
#: (:func:`_arm_bodies`); an entry lives as long as its arm.
_ARM_BODIES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _arm_bodies(arm, srdf, allowed_pairs, self_collision: bool):
    """:func:`_bodies` of the arm's own collision geometry, cached per arm and per (SRDF file with its
    modification time and size, allowed pairs, self-collision): reading the URDF's geometry and
    filtering the pairs cost milliseconds that every :class:`CollisionModel` of that arm would
    repeat. The arm's model is not expected to change after it is built (as its compiled chains)."""
    path = Path(srdf) if srdf is not None else _srdf_beside(arm)
    stamp: tuple[str, int | None, int | None] | None = None
    if path is not None:
        try:
            st = path.stat()
            stamp = (str(path.resolve()), st.st_mtime_ns, st.st_size)
        except OSError:
            stamp = (str(path), None, None)  # unreadable: not cached (read_srdf_disabled raises)
    allowed = tuple(tuple(p) for p in allowed_pairs)
    key = (stamp, allowed, bool(self_collision))
    per_arm = _ARM_BODIES.setdefault(arm, {})
    if key not in per_arm or (stamp is not None and stamp[1] is None):
        per_arm[key] = _bodies(arm, _arm_geometry(arm), srdf, allowed, self_collision)
    return per_arm[key]


def _bodies(arm, gm, srdf, allowed_pairs, self_collision: bool):
    """``(gm with its self-collision pairs, those pairs (i, j), each body's joint, each body's name)`` (module doc)."""
    if gm.ngeoms == 0:
        raise ModelError(f"arm {arm.model.name!r} has no collision geometry (no <collision> in its URDF); "
                         "pass geometry_model=pinocchio.GeometryModel")
    model = arm.model
    parent_of = {k: int(model.parents[k]) for k in range(model.njoints)}
    body_joint = [int(g.parentJoint) for g in gm.geometryObjects]
    link_of = [model.frames[g.parentFrame].name for g in gm.geometryObjects]
    names = [g.name for g in gm.geometryObjects]
    disabled = CollisionModel._disabled(arm, srdf, allowed_pairs, link_of, names)
    pairs = []
    if self_collision:
        for i in range(gm.ngeoms):
            for j in range(i + 1, gm.ngeoms):
                ji, jj = body_joint[i], body_joint[j]
                if ji == jj or parent_of[ji] == jj or parent_of[jj] == ji:
                    continue
                if frozenset((link_of[i], link_of[j])) in disabled or frozenset((names[i], names[j])) in disabled:
                    continue
                pairs.append((i, j))
    gm.removeAllCollisionPairs()
    for i, j in pairs:
        gm.addCollisionPair(pin.CollisionPair(i, j))
    return gm, tuple(pairs), tuple(body_joint), tuple(names)


def urdf_package_dirs(urdf: str | Path) -> list[str]:
    """The directories where a URDF's ``package://pkg/…`` meshes are looked for (as ``dir/pkg/…``): the
    URDF's own ancestors (a ROS package holds its URDFs, so one ancestor holds the package; e.g.
    example-robot-data's ``share/example-robot-data/robots/<robot>/urdf/<robot>.urdf`` names its meshes
    ``package://example-robot-data/robots/<robot>/meshes/…``, found under ``share``)."""
    return [str(d) for d in Path(urdf).resolve().parents]


def _arm_geometry(arm):
    """The arm's collision ``GeometryModel`` from its source, reduced like the arm's model."""
    src = getattr(arm, "source", None) or ""
    if src.startswith("example-robot-data:"):
        import example_robot_data as erd

        robot = erd.load(src.split(":", 1)[1])
        full, gm = robot.model, robot.collision_model
    elif src and Path(src).is_file():
        full = pin.buildModelFromUrdf(src)
        try:
            gm = pin.buildGeomFromUrdf(full, src, pin.GeometryType.COLLISION, package_dirs=urdf_package_dirs(src))
        except (ValueError, RuntimeError) as exc:
            raise ModelError(f"cannot read the collision geometry of {src}: {exc}") from None
    else:
        raise ModelError(f"arm {arm.model.name!r} has no URDF source to read collision geometry from; "
                         "pass geometry_model=pinocchio.GeometryModel")
    names = tuple(full.names[1:])
    if names != tuple(arm.joint_names):
        locked = [full.getJointId(n) for n in names if n not in arm.joint_names]
        if any(n not in names for n in arm.joint_names):
            raise ModelError(f"the collision model's joints {names} do not contain the arm's {arm.joint_names}")
        full, gm = pin.buildReducedModel(full, gm, locked, pin.neutral(full))
    return gm


def collision_model(arm, obstacles: Iterable[Obstacle] = (), **kwargs) -> CollisionModel:
    """:class:`CollisionModel` of ``arm`` with ``obstacles`` (keyword arguments as there)."""
    return CollisionModel(arm, obstacles, **kwargs)
