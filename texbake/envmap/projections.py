"""Environment projections (one registered entry per `projection` name) and the frames maps are read in.

Every projection maps a unit direction of the map's canonical frame (right-handed, +Y up, as OIIO's
lat-long) to image coordinates (face, s, t), s left to right and t top to bottom, and back:

- latlong: s = 0.5 - atan2(x, z) / 2 pi, t = acos(y) / pi: the center looks along +Z, s = 0.25 along
  +X, row 0 is the zenith (equal to OIIO's `environment()` lookups). Files are read and written in the
  orientation LATLONG_ORIENTATIONS names (default `khronos`: +X at the center, a quarter turn from this frame).
- cube: six square faces +X -X +Y -Y +Z -Z with OpenGL's face table (as KTX2 and Vulkan): on +X,
  s -> -z and t -> -y; -X: s -> +z, t -> -y; +Y: s -> +x, t -> +z; -Y: s -> +x, t -> -z;
  +Z: s -> +x, t -> -y; -Z: s -> -x, t -> -y.
- mirrorball: a chrome ball seen from +Z by an orthographic camera looking down -Z.
- angular: Debevec's light probe: the distance from the center is the angle from -Z over pi.
- dualparaboloid: two faces, z >= 0 and z < 0 (Heidrich & Seidel 1998).
- octahedral: Cigolle et al. 2014 with the pole on +Y (the upper hemisphere is the inner diamond).
- octahedral_equal_area: pbrt-v4's equal-area octahedral square (Clarberg 2008), pole on +Y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from texbake.envmap import _kernels as k
from texbake.errors import ConfigError
from texbake.registry import registrar


@dataclass(frozen=True)
class Projection:
    """An environment projection.

    Attributes
    ----------
    name : str
    kernel : int
        The compiled kernels' id of this projection (texbake.envmap._kernels).
    faces : int
        Images per map (6 for a cube, 2 for a dual paraboloid).
    aspect : int
        A face's width over its height (2 for lat-long).
    """

    name: str
    kernel: int
    faces: int = 1
    aspect: int = 1
    disc: bool = False
    """Only a disc of the image holds directions (mirror ball, angular map)."""


PROJECTIONS: dict[str, Projection] = {}
projection = registrar(PROJECTIONS, lambda fn, **kw: Projection(fn.__name__, **kw))


@projection("latlong", kernel=k.LATLONG, aspect=2)
def latlong() -> None:
    """Equirectangular: longitude across, latitude down."""


@projection("cube", kernel=k.CUBE, faces=6)
def cube() -> None:
    """Six faces of a cube, OpenGL's face table."""


@projection("mirrorball", kernel=k.MIRRORBALL, disc=True)
def mirrorball() -> None:
    """What a photograph of a chrome ball holds (sphere map)."""


@projection("angular", kernel=k.ANGULAR, disc=True)
def angular() -> None:
    """Debevec's angular map (light probe)."""


@projection("dualparaboloid", kernel=k.DUALPARABOLOID, faces=2)
def dualparaboloid() -> None:
    """Two paraboloid images, front (z >= 0) and back."""


@projection("octahedral", kernel=k.OCTAHEDRAL)
def octahedral() -> None:
    """The sphere folded onto an octahedron, unfolded to a square."""


@projection("octahedral_equal_area", kernel=k.EQUAL_AREA)
def octahedral_equal_area() -> None:
    """Equal-area octahedral square: every texel covers the same solid angle."""


def get(name: str) -> Projection:
    """The projection called `name`; a ConfigError naming the choices otherwise."""
    try:
        return PROJECTIONS[name]
    except KeyError:
        raise ConfigError(f"unknown projection '{name}' (choose from {', '.join(PROJECTIONS)})") from None


def face_shape(proj: Projection, size: int) -> tuple[int, int, int]:
    """(faces, height, width) of a map whose faces are `size` texels high."""
    return proj.faces, size, size * proj.aspect


# Frames: where a file's canonical frame sits in texbake's world ---------------------------------

# Cube conventions: the matrix taking texbake's world directions (right-handed, +Y up, glTF's) to the
# direction a `samplerCube` of that API is looked up with; faces always follow OpenGL's table.
CONVENTIONS: dict[str, np.ndarray] = {
    # OpenGL, Vulkan and KTX2: the world's directions as they are.
    "opengl": np.eye(3),
    # glTF's IBL: glTF-Sample-Viewer samples its cubes with world directions, and glTF-IBL-Sampler
    # (lib/shaders/filter.frag `uvToXYZ`) writes OpenGL's face table unmirrored: the same as `opengl`.
    "gltf": np.eye(3),
    # three.js's CubeTexture (flipEnvMap = -1 for cube textures): x mirrored, so a face reads unmirrored
    # from inside a right-handed world.
    "threejs": np.diag([-1.0, 1.0, 1.0]),
    # Left-handed +Y-up APIs and engines (Direct3D, Unity): z flips between the handednesses.
    "directx": np.diag([1.0, 1.0, -1.0]),
    "unity": np.diag([1.0, 1.0, -1.0]),
    # Unreal: left-handed, +Z up, X forward (glTF's +Z), Y right (glTF's -X), Z = glTF's +Y.
    "unreal": np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
}

# The map's pole by name: `y` (texbake's and OIIO's default) or `z` (maps made for a +Z-up world).
UP_AXES: dict[str, tuple[float, float, float]] = {"y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def pole_frame(up: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    """(3, 3) the smallest rotation taking the unit direction `up` to +Y (identity for +Y; a half turn
    about +X for -Y)."""
    u = np.asarray(up, np.float64) / np.linalg.norm(up)
    y = np.array([0.0, 1.0, 0.0])
    c = float(u @ y)
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    v = np.cross(u, y)
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


# Lat-long orientations: the matrix taking a file's lat-long frame to the canonical one above.
LATLONG_ORIENTATIONS: dict[str, np.ndarray] = {
    # glTF-IBL-Sampler lib/shaders/filter.frag `dirToUV` (u = 0.5 + atan2(z, x) / 2 pi), three.js
    # common.glsl.js `equirectUv` and Blender's world: +X at the center, +Z at u = 0.75.
    "khronos": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
    # OIIO's TextureSystem::environment (RenderMan's convention): +Z at the center.
    "oiio": np.eye(3),
}


def oriented(frame_: np.ndarray, projection: str, latlong: str = "khronos") -> np.ndarray:
    """(3, 3) `frame_` of a file in `projection`: a lat-long's turned to the `latlong` orientation."""
    if latlong not in LATLONG_ORIENTATIONS:
        raise ConfigError(f"unknown lat-long orientation '{latlong}' (choose from {', '.join(LATLONG_ORIENTATIONS)})")
    return LATLONG_ORIENTATIONS[latlong] @ frame_ if projection == "latlong" else frame_


def frame(
    up: str | tuple[float, float, float] = "y",
    rotation: float = 0.0,
    convention: str = "opengl",
    projection: str = "cube",
    latlong: str = "khronos",
) -> np.ndarray:
    """(3, 3) matrix taking world directions to the canonical frame of a file in `projection`.

    Parameters
    ----------
    up : the world direction of the map's pole: `y`, `z` or a vector (pole_frame).
    rotation : degrees the map is turned about its pole: a direction d reads the unturned map at d
        turned by +rotation about `up` (right-hand rule).
    convention : cube-map convention (CONVENTIONS).
    projection, latlong : a lat-long file's orientation (LATLONG_ORIENTATIONS); other projections ignore it.
    """
    if isinstance(up, str) and up not in UP_AXES:
        raise ConfigError(f"unknown up axis '{up}' (choose from {', '.join(UP_AXES)})")
    if convention not in CONVENTIONS:
        raise ConfigError(f"unknown convention '{convention}' (choose from {', '.join(CONVENTIONS)})")
    a = np.radians(rotation)
    turn = np.array([[np.cos(a), 0.0, np.sin(a)], [0.0, 1.0, 0.0], [-np.sin(a), 0.0, np.cos(a)]])
    world = CONVENTIONS[convention] @ turn @ pole_frame(UP_AXES[up] if isinstance(up, str) else up)
    return oriented(world, projection, latlong)


def to_image(proj: Projection, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Image coordinates of canonical unit directions (N, 3): face (N,) int, s (N,), t (N,)."""
    return k.to_image_many(proj.kernel, np.ascontiguousarray(dirs, np.float64).reshape(-1, 3))


def to_world(proj: Projection, face: np.ndarray, s: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Canonical unit directions (N, 3) of image points, and (N,) whether each lies on the map."""
    return k.to_direction_many(
        proj.kernel,
        np.ascontiguousarray(face, np.int64),
        np.ascontiguousarray(s, np.float64),
        np.ascontiguousarray(t, np.float64),
    )
