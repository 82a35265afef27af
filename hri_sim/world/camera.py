"""Offscreen cameras: colour and metric depth from one render pass, and pinhole intrinsics.

:class:`OffscreenCamera` is a :class:`mujoco.Renderer` that reads the colour and the depth buffer
of the same pass (``mujoco.Renderer`` renders once per buffer, which doubles the cost of a water
frame) and converts depth to metres with float32 arithmetic. Shadows and reflections are off
unless asked for: on a software rasteriser each costs several times the frame time. A camera's
intrinsics follow MuJoCo's pinhole model: square pixels, vertical field of view ``fovy``,
principal point at the image centre, pixel ``(u, v)`` centred at ``(u + 0.5, v + 0.5)``.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import math

from hri_sim.world import gl

gl.import_mujoco()  # chooses the GL backend before mujoco loads it

import cv2  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["OffscreenCamera", "intrinsics", "ray_length_factor"]

# Slack added to every bounding radius when culling, m: the frustum planes are computed in
# float64 here and in float32 by OpenGL, and a millimetre covers any difference.
_CULL_MARGIN_M = 1e-3
# Anisotropic texture filtering (GL_EXT_texture_filter_anisotropic): the texture parameter, the
# implementation's limit, and the degree asked for (16, every GL that has the extension offers it).
_GL_TEXTURE_MAX_ANISOTROPY = 0x84FE
_GL_MAX_TEXTURE_MAX_ANISOTROPY = 0x84FF
_ANISOTROPY = 16.0


def intrinsics(fovy_deg: float, width: int, height: int) -> tuple[float, float, float, float]:
    """``(fx, fy, cx, cy)`` in pixels for MuJoCo's pinhole camera."""
    f = (height / 2) / math.tan(math.radians(fovy_deg) / 2)
    return f, f, width / 2, height / 2


def ray_length_factor(fovy_deg: float, width: int, height: int) -> np.ndarray:
    """Per-pixel ratio of range along the ray to depth along the optical axis, ``(H, W)`` float32."""
    fx, fy, cx, cy = intrinsics(fovy_deg, width, height)
    x = (np.arange(width, dtype=np.float64) + 0.5 - cx) / fx
    y = (np.arange(height, dtype=np.float64) + 0.5 - cy) / fy
    return np.sqrt(1 + x[None, :] ** 2 + y[:, None] ** 2).astype(np.float32)


def _current_context_query(gl_context):
    """A function telling whether ``gl_context`` (an EGL context of mujoco.Renderer) is current
    in the calling thread, or None where that cannot be asked (other backends)."""
    handle = getattr(gl_context, "_context", None)
    address = getattr(handle, "address", None)
    name = ctypes.util.find_library("EGL")
    if gl.gl_backend() != "egl" or address is None or name is None:
        return None
    # Straight from libEGL (the library PyOpenGL loaded for MuJoCo, so the same per-thread
    # state): PyOpenGL's wrapper costs ten times the call.
    get_current = ctypes.CDLL(name).eglGetCurrentContext
    get_current.restype = ctypes.c_void_p
    get_current.argtypes = []
    return lambda: get_current() == address


class OffscreenCamera(mujoco.Renderer):
    """A renderer for one model that returns RGB and depth of the same pass.

    Parameters
    ----------
    model : mujoco.MjModel
    width, height : int
        Image size, pixels (at most the model's offscreen buffer).
    shadows, reflections : bool, keyword-only
        Renderer effects, off by default.
    cull : bool, keyword-only
        Leave geoms and sites outside the view frustum out of the scene (default); the image is
        the same either way. Ignored with shadows or reflections, where objects out of view
        still cast shadows or show in mirrors. The bounding radii are read from the model when
        the camera is made (the world never resizes geoms afterwards).

    Raises
    ------
    RuntimeError
        If no offscreen OpenGL context can be made; the message names the OS packages needed.
    """

    def __init__(self, model: "mujoco.MjModel", width: int, height: int, *, shadows: bool = False,
                 reflections: bool = False, cull: bool = True) -> None:
        try:
            super().__init__(model, height=height, width=width)
        except ValueError:
            raise
        except Exception as exc:  # the GL backends raise ImportError, OSError, FatalError, …
            raise gl.gl_error(exc) from None
        gl.note_context()  # a process forked from this one can no longer make its own (hri_sim.envs.vector)
        for attr in ("_rect", "_mjr_context", "_gl_context", "_scene"):
            if not hasattr(self, attr):  # mujoco.Renderer's internals this class relies on
                raise RuntimeError(f"mujoco {mujoco.__version__}: mujoco.Renderer has no {attr}; "
                                   "hri_sim's camera needs mujoco >= 3.2")
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = bool(reflections)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = False
        extent = model.stat.extent
        self.near = float(model.vis.map.znear * extent)
        self.far = float(model.vis.map.zfar * extent)
        # Reversed-Z depth buffer (MuJoCo >= 3.0, readDepthMap = ZEROFAR): z = d / (buffer + c).
        self._c = np.float32(self.near / (self.far - self.near))
        self._d = np.float32(self.far * self.near / (self.far - self.near))
        self._current_context = _current_context_query(self._gl_context)
        self._option = mujoco.MjvOption()
        self._cameras: dict[int, mujoco.MjvCamera] = {}
        hidden_geom = [g for g in range(mujoco.mjNGROUP) if not self._option.geomgroup[g]]
        hidden_site = [g for g in range(mujoco.mjNGROUP) if not self._option.sitegroup[g]]
        self._cull = bool(cull) and not shadows and not reflections and bool(hidden_geom) and bool(hidden_site)
        if self._cull:
            # Culled objects go to a group the scene option does not draw, for one update.
            self._hidden_groups = (hidden_geom[0], hidden_site[0])
            # geom_rbound is the radius about the geom's frame; 0 means unbounded (planes).
            rbound = model.geom_rbound
            self._geom_radius = np.where(rbound > 0, rbound + _CULL_MARGIN_M, np.inf)[:, None]
            # A site's sizes add up to at least its bounding radius, whatever its type.
            self._site_radius = (model.site_size.sum(axis=1) + _CULL_MARGIN_M)[:, None]
            self._saved_groups = (model.geom_group.copy(), model.site_group.copy())
            self._frusta: dict[int, tuple[np.ndarray, np.ndarray] | None] = {}
        self._ray_key = None
        self._ray_numerator = None
        self._anisotropy: float | None = None  # the degree of anisotropic filtering, once asked
        self._anisotropic: set[int] = set()
        h, w = self.height, self.width
        self._rgb_gl = np.empty((h, w, 3), np.uint8)
        self._rgb = np.empty((h, w, 3), np.uint8)
        self._z_gl = np.empty((h, w), np.float32)
        self._zbuf = np.empty((h, w), np.float32)
        self._range = np.empty((h, w), np.float32)

    def _make_current(self) -> None:
        # eglMakeCurrent through PyOpenGL costs tens of microseconds in a busy process; asking
        # libEGL which context is current well under one. Other backends always make it current.
        if self._gl_context and (self._current_context is None or not self._current_context()):
            self._gl_context.make_current()

    def upload_texture(self, texture_id: int) -> None:
        """Send the model's current ``tex_data`` of one texture to this renderer's GPU copy."""
        self._make_current()
        mujoco.mjr_uploadTexture(self.model, self._mjr_context, texture_id)
        if texture_id in self._anisotropic:
            self._filter_anisotropically((texture_id,))

    def filter_anisotropically(self, texture_ids) -> bool:
        """Sample these 2-D textures with anisotropic filtering from now on (through every later
        upload). False, and nothing changed, where the GL does not offer it.

        MuJoCo filters textures trilinearly: a face seen at a slant is minified along one axis
        only, but its mipmap level is chosen by that axis, so it is blurred along both (a card
        turned 60° from the line of sight, read in full face-on, rendered too blurred to read a
        bit). A lens has no such blur; 16x anisotropic sampling takes the level from the less
        minified axis. Only the tag faces need it: the seabed's texture, seen at grazing angles
        across most of the frame, would cost several times the frame's render.
        """
        ids = tuple(int(t) for t in texture_ids)
        if self._anisotropy is None:
            from OpenGL import GL  # noqa: PLC0415  (PyOpenGL, which MuJoCo's GL contexts load)

            self._make_current()
            try:
                limit = float(GL.glGetFloatv(_GL_MAX_TEXTURE_MAX_ANISOTROPY))
            except GL.GLError:
                limit = 0.0
            self._anisotropy = min(_ANISOTROPY, limit) if limit > 1.0 else 0.0
        if not self._anisotropy:
            return False
        self._anisotropic.update(ids)
        self._filter_anisotropically(ids)
        return True

    def _filter_anisotropically(self, texture_ids) -> None:
        from OpenGL import GL  # noqa: PLC0415

        self._make_current()
        for t in texture_ids:
            if self.model.tex_type[t] == mujoco.mjtTexture.mjTEXTURE_2D:
                GL.glBindTexture(GL.GL_TEXTURE_2D, int(self._mjr_context.texture[t]))
                GL.glTexParameterf(GL.GL_TEXTURE_2D, _GL_TEXTURE_MAX_ANISOTROPY, self._anisotropy)
        GL.glBindTexture(GL.GL_TEXTURE_2D, 0)

    def capture(self, data: "mujoco.MjData", camera_id: int, *, depth: bool
                ) -> tuple[np.ndarray, np.ndarray | None]:
        """Render camera ``camera_id``: RGB ``(H, W, 3)`` uint8 and, if asked, the raw depth buffer.

        The depth buffer (``(H, W)`` float32, reversed Z: 0 at the far plane) converts to metres
        with :meth:`depth_from_buffer` or :meth:`range_from_buffer`. Both arrays are this
        camera's own buffers, overwritten by the next capture: copy what you keep. (Fresh
        multi-megabyte arrays per frame cost more in page faults than the render itself.)
        """
        self._update_scene(data, camera_id)
        self._make_current()
        mujoco.mjr_render(self._rect, self.scene, self._mjr_context)
        mujoco.mjr_readPixels(self._rgb_gl, self._z_gl if depth else None, self._rect, self._mjr_context)
        # OpenGL rows start at the bottom.
        rgb = cv2.flip(self._rgb_gl, 0, dst=self._rgb)
        return rgb, (cv2.flip(self._z_gl, 0, dst=self._zbuf) if depth else None)

    def _update_scene(self, data: "mujoco.MjData", camera_id: int) -> None:
        camera = self._cameras.get(camera_id)
        if camera is None:
            if not 0 <= camera_id < self.model.ncam:
                raise ValueError(f"camera id {camera_id} is out of range [0, {self.model.ncam})")
            camera = self._cameras[camera_id] = mujoco.MjvCamera()
            camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
            camera.fixedcamid = camera_id
        frustum = self._frustum(camera_id) if self._cull else None
        if frustum is None:
            mujoco.mjv_updateScene(self.model, data, self._option, None, camera, mujoco.mjtCatBit.mjCAT_ALL,
                                   self.scene)
            return
        # The frustum's planes in the world: outward normals (6, 3) and offsets (6,).
        normals_cam, offsets_cam = frustum
        rot = data.cam_xmat[camera_id].reshape(3, 3)
        normals = normals_cam @ rot.T
        offsets = offsets_cam - normals @ data.cam_xpos[camera_id]
        geoms_out = ((data.geom_xpos @ normals.T + offsets) > self._geom_radius).any(axis=1)
        sites_out = ((data.site_xpos @ normals.T + offsets) > self._site_radius).any(axis=1)
        m = self.model
        saved_geom, saved_site = self._saved_groups
        np.copyto(saved_geom, m.geom_group)
        np.copyto(saved_site, m.site_group)
        try:
            np.putmask(m.geom_group, geoms_out, self._hidden_groups[0])
            np.putmask(m.site_group, sites_out, self._hidden_groups[1])
            mujoco.mjv_updateScene(m, data, self._option, None, camera, mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        finally:
            np.copyto(m.geom_group, saved_geom)
            np.copyto(m.site_group, saved_site)

    def _frustum(self, camera_id: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Outward unit normals ``(6, 3)`` and offsets ``(6,)`` of the view frustum's planes in
        the camera frame (a point ``p`` is outside a plane where ``n . p + offset > 0``), or None
        for a camera that is not a pinhole given by ``fovy`` (those are not culled)."""
        if camera_id not in self._frusta:
            m = self.model
            frustum = None
            if m.cam_projection[camera_id] == mujoco.mjtProjection.mjPROJ_PERSPECTIVE and \
                    not np.any(m.cam_sensorsize[camera_id]):
                ty = math.tan(math.radians(float(m.cam_fovy[camera_id])) / 2)
                tx = ty * self.width / self.height
                nx, ny = math.hypot(1.0, tx), math.hypot(1.0, ty)
                # Camera frame: x right, y up, looking along -z; depth = -z.
                normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0],
                                    [1 / nx, 0.0, tx / nx], [-1 / nx, 0.0, tx / nx],
                                    [0.0, 1 / ny, ty / ny], [0.0, -1 / ny, ty / ny]])
                offsets = np.array([self.near, -self.far, 0.0, 0.0, 0.0, 0.0])
                frustum = (normals, offsets)
            self._frusta[camera_id] = frustum
        return self._frusta[camera_id]

    def depth_from_buffer(self, zbuf: np.ndarray) -> np.ndarray:
        """Metres along the optical axis, a new ``(H, W)`` float32 array; ``+inf`` where nothing
        is in view."""
        z = cv2.divide(float(self._d), cv2.add(zbuf, float(self._c)))
        z[zbuf <= 0.0] = np.inf
        return z

    def range_from_buffer(self, zbuf: np.ndarray, ray_factor: np.ndarray) -> np.ndarray:
        """Metres along each pixel's ray, ``(H, W)`` float32 (this camera's buffer), given
        :func:`ray_length_factor`.

        Where nothing is in view the range is the far plane's (km: the water model's
        transmission there is zero to float precision), which saves a masking pass per frame.
        """
        key = id(ray_factor)
        if self._ray_key != key:
            self._ray_numerator = (ray_factor * self._d).astype(np.float32)
            self._ray_key = key
        cv2.add(zbuf, float(self._c), dst=self._range)
        return cv2.divide(self._ray_numerator, self._range, dst=self._range)
