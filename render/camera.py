"""Cameras: plain data that map world points (m) to pixels, depth and pixels per metre.

Perspective (pinhole): look-at from `eye` to `target`, vertical field of view `fov` (degrees),
y up. With d = p - eye in the camera basis (right, up, forward):

    z = d . forward,  px = W/2 + f (d . right) / z,  py = H/2 + f (d . up) / z,  ppu = f / z
    f = (H / 2) / tan(fov / 2)   (pixels; the same f horizontally, so pixels are square)

Orthographic: the same basis, px = W/2 + s (d . right), py = H/2 + s (d . up), s = H / height.
Pixel (i, j) covers [i, i+1) x [j, j+1) with j up (the row flip happens only when writing u8).
Points with z < near are culled. A CameraPath interpolates keyframes for a moving camera.

Depth of field (thin lens, perspective only): a lens of diameter `aperture` m focused at distance
`focus` m images a point at depth z as a disc of radius

    c = (aperture / 2) f |1 / focus - 1 / z|   (pixels)

(the pinhole's f; exact for a thin lens whose focal length is small against focus). The splatting
layers widen each footprint by it (see render.raster), and with blur_surfaces what the opaque
layers drew is blurred by a gather over it (render.defocus); aperture 0 is a pinhole, all in focus.
"""

import dataclasses
import functools
import math

import numpy as np

from fx import validate
from fx.errors import ParameterError

# layout of the packed camera passed to kernels (see Camera.packed)
PACKED = 20
COC, INVERSE_FOCUS = 17, 18  # the depth of field's numbers in it: c = cam[COC] |cam[INVERSE_FOCUS] - 1 / z|


@dataclasses.dataclass(frozen=True)
class Camera:
    """A camera (parameters). kind: "perspective" or "orthographic"; eye, target, up: (3,) m;
    fov: degrees (perspective); height: m of world shown vertically (orthographic); near: m.
    aperture: m, the lens diameter for depth of field (0: a pinhole, everything sharp); focus: m,
    the distance in focus (None: the target's distance); blur_surfaces: whether the opaque layers
    (a floor, quads) are blurred too, by a gather after them (render.defocus; it costs a few ms a
    frame at 640x360), or stay sharp while the splatting layers blur."""

    eye: tuple = (0.0, 1.0, 5.0)
    target: tuple = (0.0, 1.0, 0.0)
    up: tuple = (0.0, 1.0, 0.0)
    fov: float = 45.0
    kind: str = "perspective"
    height: float = 4.0
    near: float = 0.05
    aperture: float = 0.0
    focus: float | None = None
    blur_surfaces: bool = False

    def __post_init__(self):
        for name in ("eye", "target", "up"):
            object.__setattr__(self, name, validate.vector3(name, getattr(self, name)))
        validate.choice("kind", self.kind, ("perspective", "orthographic"))
        validate.scalar("fov", self.fov, low=1.0, high=179.0)
        validate.scalar("height", self.height, low=0.0, low_open=True)
        validate.scalar("near", self.near, low=0.0, low_open=True)
        validate.scalar("aperture", self.aperture, low=0.0, high=10.0)
        if self.focus is not None:
            validate.scalar("focus", self.focus, low=0.0, low_open=True)
        validate.flag("blur_surfaces", self.blur_surfaces)
        if self.kind == "orthographic" and self.aperture > 0.0:
            raise ParameterError(f"aperture={self.aperture} is not allowed; depth of field needs a perspective camera")
        if np.linalg.norm(np.subtract(self.target, self.eye)) < 1e-9:
            raise ParameterError(f"eye={self.eye} and target={self.target} coincide; the camera needs a direction")
        forward = np.subtract(self.target, self.eye)
        if np.linalg.norm(np.cross(forward, self.up)) < 1e-9 * np.linalg.norm(forward):
            raise ParameterError(f"up={self.up} is parallel to the view direction; use another up vector")

    def basis(self):
        """(right, up, forward) unit vectors of the camera frame."""
        forward = np.subtract(self.target, self.eye)
        forward = forward / np.linalg.norm(forward)
        right = np.cross(forward, self.up)
        right /= np.linalg.norm(right)
        return right, np.cross(right, forward), forward

    def focal(self, height_px: int) -> float:
        """f in pixels (perspective) or pixels per metre (orthographic)."""
        if self.kind == "orthographic":
            return height_px / self.height
        return (height_px / 2) / math.tan(math.radians(self.fov) / 2)

    def focus_distance(self) -> float:
        """m: the distance in focus (the target's when focus is None)."""
        if self.focus is not None:
            return float(self.focus)
        return float(np.linalg.norm(np.subtract(self.target, self.eye)))

    def packed(self, width: int, height: int) -> np.ndarray:
        """The camera as float32 numbers for kernels: eye, right, up, forward, f, W/2, H/2, ortho,
        near, then the depth of field's (aperture / 2) f and 1 / focus (see the module docstring)."""
        return self._pack(width, height, *self.basis(), self.eye)

    def mirrored(self, width: int, height: int, plane_y: float, shrink: int = 1) -> np.ndarray:
        """The packed camera that draws the world reflected in the horizontal plane y = plane_y as it
        is seen in that plane: a point p under it lands where its mirror image R p lands under this
        camera (R flips y about the plane), so the kernels need no change to draw reflections. With
        shrink, onto a buffer whose texel k spans pixels shrink k ... shrink (k + 1) of the width x
        height frame: f, the centre and the circle of confusion divided by shrink."""
        flip = np.array([1.0, -1.0, 1.0])
        eye = np.array(self.eye) * flip + np.array([0.0, 2.0 * plane_y, 0.0])
        out = self._pack(width, height, *(v * flip for v in self.basis()), eye)
        out[12:15] /= shrink
        out[COC] /= shrink
        return out

    def _pack(self, width, height, right, up, forward, eye) -> np.ndarray:
        out = np.zeros(PACKED, dtype=np.float32)
        out[0:3], out[3:6], out[6:9], out[9:12] = eye, right, up, forward
        out[12] = self.focal(height)
        out[13], out[14] = width / 2, height / 2
        out[15] = 1.0 if self.kind == "orthographic" else 0.0
        out[16] = self.near
        if self.kind == "perspective":
            out[COC] = 0.5 * self.aperture * out[12]
            out[INVERSE_FOCUS] = 1.0 / self.focus_distance()
        return out

    def project(self, points, width: int, height: int):
        """Project (n, 3) points: (px, py, depth, ppu, visible) as numpy arrays."""
        pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
        right, up, forward = self.basis()
        d = pts - np.asarray(self.eye)
        z = d @ forward
        f = self.focal(height)
        if self.kind == "orthographic":
            scale = np.full(len(pts), f)
        else:
            scale = np.where(z > 0, f / np.where(z > 0, z, 1.0), 0.0)
        px = width / 2 + scale * (d @ right)
        py = height / 2 + scale * (d @ up)
        return px, py, z, scale, z >= self.near

    def at(self, t: float) -> "Camera":
        return self

    moves = False  # a still camera (see CameraPath.moves)


def through_pixels(cam: np.ndarray, x, y, base) -> list:
    """base + a right + b up, as its three components (arrays broadcast from x and y), with (a, b) pixel
    position (x, y)'s offset from the image centre over the focal length in pixels, from the packed
    camera (PACKED): with base its forward axis, a perspective camera's ray directions (unnormalised,
    as the kernels' pixel_ray makes them before it normalises); with base its eye, an orthographic
    camera's ray origins. NumPy, for the traces made on the host."""
    a, b = (x - cam[13]) / cam[12], (y - cam[14]) / cam[12]
    return [base[c] + a * cam[3 + c] + b * cam[6 + c] for c in range(3)]


@dataclasses.dataclass(frozen=True)
class CameraPath:
    """A moving camera: keyframes [(t seconds, Camera)], linearly interpolated in eye, target, up,
    fov, height, aperture and focus distance, held before the first and after the last; all keys
    share one kind and one blur_surfaces."""

    keys: tuple

    def __post_init__(self):
        keys = tuple(sorted(self.keys, key=lambda k: k[0]))
        if not keys or any(not isinstance(c, Camera) for _, c in keys):
            raise ParameterError("CameraPath needs keyframes [(t, Camera), ...]")
        if len({c.kind for _, c in keys}) > 1:
            raise ParameterError("CameraPath keyframes must all be perspective or all orthographic")
        if len({c.blur_surfaces for _, c in keys}) > 1:
            raise ParameterError("CameraPath keyframes must all blur surfaces or none (blur_surfaces)")
        object.__setattr__(self, "keys", keys)

    @functools.cached_property  # the renderer asks every frame
    def moves(self) -> bool:
        """Whether its keyframes differ (what is traced per pixel under it is traced every frame)."""
        return len({camera for _, camera in self.keys}) > 1

    def at(self, t: float) -> Camera:
        times = [k for k, _ in self.keys]
        if t <= times[0]:
            return self.keys[0][1]
        if t >= times[-1]:
            return self.keys[-1][1]
        k = int(np.searchsorted(times, t, side="right")) - 1
        (t0, a), (t1, b) = self.keys[k], self.keys[k + 1]
        u = (t - t0) / (t1 - t0)

        def mix(x, y):
            return tuple((1 - u) * np.asarray(x) + u * np.asarray(y))

        return dataclasses.replace(
            a,
            eye=mix(a.eye, b.eye),
            target=mix(a.target, b.target),
            up=mix(a.up, b.up),
            fov=(1 - u) * a.fov + u * b.fov,
            height=(1 - u) * a.height + u * b.height,
            aperture=(1 - u) * a.aperture + u * b.aperture,
            focus=None
            if a.focus is None and b.focus is None
            else (1 - u) * a.focus_distance() + u * b.focus_distance(),
        )
